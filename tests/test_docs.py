"""The README stays a true landing page: its examples run, its env table lists the registered
ids, its scoreboard is the committed one, and every link points at a file that exists."""

from __future__ import annotations

import re
from pathlib import Path

import auv_gym

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def test_readme_python_examples_run() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_readme_names_every_registered_id() -> None:
    text = README.read_text()
    for env_id in auv_gym.ENV_IDS:
        assert f"`{env_id}`" in text, env_id


def test_readme_scoreboard_is_the_committed_one() -> None:
    committed = (ROOT / "baselines/results/bench/scoreboard.md").read_text().split("\n\n")[1].strip()
    assert committed.startswith("| policy |")
    assert committed in README.read_text()


def test_readme_links_point_at_files_that_exist() -> None:
    targets = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README.read_text())
    local = [t for t in targets if "://" not in t]
    assert len(local) >= 15  # the docs pages, the changelog and the figure
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, missing


def test_readme_is_a_landing_page() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    for internal in ("issue-", "SPEC §", "the issue"):
        assert internal not in text
