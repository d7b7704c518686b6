"""The documentation's generated tables (docs/_ext): the schema they read from the kernel and
the Markdown-docstring conversion. The site itself is built by ``bash docs/build.sh``."""

from __future__ import annotations

import inspect
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs" / "_ext"))

import auvgym_docs
import auvgym_schema as schema

from auv_gym.envs.tracking import TrackingEnv

SECTIONS = ("reward", "envelope", "params", "init", "trajectory", "random_family", "disturbance", "accel",
            "current", "obs_noise", "actuator", "scale")


def test_every_field_of_every_section_has_a_type_default_range_and_unit() -> None:
    seen = 0
    for name in SECTIONS:
        for _kind, cfg, path, defaults_from in auvgym_docs._section(name):
            for f in schema.fields_of(cfg, path, defaults_from):
                assert f.type and f.default and f.range and f.unit, (name, f)
                seen += 1
    assert seen > 80


def test_ranges_are_the_kernels() -> None:
    cfg = schema.base_config()
    ranges = {f.name: f.range for f in schema.fields_of(cfg, ("reward",))}
    assert ranges["w_track"] == "[0, 100]"          # check_range: closed
    assert ranges["track_scale_m"] == "(0, 100]"    # check_range_open_lo: open below
    assert schema._range(cfg, ("substeps",)) == "[1, 1000]"
    with pytest.raises(ValueError, match=r"invalid reward\.w_track = 101"):
        schema.with_at(("reward", "w_track"), 101.0)


def test_required_and_kernel_defaults_are_told_apart() -> None:
    spec = schema.KIND_EXAMPLES["accel"]["gauss_markov"]
    cfg = schema.with_at(("randomization", "accel"), spec)
    fields = {f.name: f for f in schema.fields_of(cfg, ("randomization", "accel"), "kernel")}
    assert fields["tau_s"].default == "required"
    assert fields["mean_u"].default == "0"


def test_a_field_without_a_unit_fails_the_build() -> None:
    with pytest.raises(ValueError, match="no unit known"):
        schema.unit_of("mystery")


def test_markdown_docstrings_become_rubrics_and_list_tables() -> None:
    lines = inspect.getdoc(TrackingEnv).splitlines()
    assert auvgym_docs.is_markdown_docstring(lines)
    rst = auvgym_docs.markdown_docstring_to_rst(lines)
    for section in ("Description", "Action Space", "Observation Space", "Rewards", "Starting State", "Episode End",
                    "Arguments", "Vectorized Environment", "Version History"):
        assert f".. rubric:: {section}" in rst
    assert not any(line.lstrip().startswith(("|---", "## ")) for line in rst)
    assert rst.count(".. list-table::") == sum(1 for line in lines if line.lstrip().startswith("|---"))


def test_a_pipe_inside_code_does_not_split_a_cell() -> None:
    assert auvgym_docs._split_row("| a | ``|x|`` | b |") == ["a", "``|x|``", "b"]
