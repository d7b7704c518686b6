"""The README stays true: its observation table follows OBS_NAMES, its examples run."""

from __future__ import annotations

import re
from pathlib import Path

import auv_gym

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_observation_table_lists_obs_names_in_order() -> None:
    text = README.read_text()
    rows = re.findall(r"^\| (\d+) \| `([a-z_0-9]+)` \|", text, flags=re.M)
    names = [name for _, name in rows if name in auv_gym.OBS_NAMES]
    assert [int(i) for i, n in rows if n in auv_gym.OBS_NAMES] == list(range(len(auv_gym.OBS_NAMES)))
    assert tuple(names) == auv_gym.OBS_NAMES


def test_readme_python_examples_run() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_env_docstring_matches_the_registered_ids() -> None:
    text = README.read_text()
    for env_id in auv_gym.ENV_IDS:
        assert f"`{env_id}`" in text
