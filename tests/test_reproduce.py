"""The paper reproduction (SPEC §6) through the Python path, and the `auv-gym reproduce`
command: its outputs exist and its tables equal the committed docs/reproduce/tables.json."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from auv_gym import reproduce
from auv_gym.cli import main
from auv_gym.controllers import convergence_time, simulate

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "docs" / "reproduce"
DT = 1e-3  # SPEC §6 allows dt <= 1e-3 for the outcomes; the committed figures use 2e-4


@pytest.fixture(scope="module")
def traces() -> reproduce.Traces:
    return reproduce.run_cases(DT)


def _t(tr: dict, sig: str, eps: float = 0.05) -> float:
    t = convergence_time(tr["t"], tr[sig], eps)
    if t is None:
        raise AssertionError(f"{sig} never settles below {eps}")
    return t


def _max_pos_err_after(tr: dict, t0: float) -> float:
    m = tr["t"] >= t0
    return float(np.maximum(np.abs(tr["x_e"][m]), np.abs(tr["y_e"][m])).max())


def test_nftsm_surge_error_converges_within_0_1_s_of_the_paper(traces: reproduce.Traces) -> None:
    assert abs(_t(traces[(1, "NFTSM")], "u_e") - 0.25) <= 0.1
    assert abs(_t(traces[(2, "NFTSM")], "u_e") - 0.4) <= 0.1


def test_case2_nftsm_sway_error_within_20_percent_of_2_5_s(traces: reproduce.Traces) -> None:
    assert abs(_t(traces[(2, "NFTSM")], "v_e") - 2.5) <= 0.2 * 2.5


@pytest.mark.parametrize("case", [1, 2])
def test_nftsm_sway_error_converges_faster_than_ntsmc(traces: reproduce.Traces, case: int) -> None:
    assert _t(traces[(case, "NFTSM")], "v_e") < _t(traces[(case, "NTSMC")], "v_e")


@pytest.mark.parametrize("key", [(c, n) for c in (1, 2, 3) for n in ("NFTSM", "NTSMC")], ids=str)
def test_position_errors_settle_well_before_20_s(traces: reproduce.Traces, key: tuple[int, str]) -> None:
    """|x_e|, |y_e| < 0.01 m from 15 s on (measured: settled below 0.01 m by 6-9 s, below
    7e-4 m from 15 s on), and no guard engagement from the rest start."""
    tr = traces[key]
    assert _max_pos_err_after(tr, 15.0) < 0.01
    for sig in ("x_e", "y_e"):
        assert convergence_time(tr["t"], tr[sig], 0.01) < 12.0
    assert tr["guard_count"] == 0


def test_case3_tracks_as_case1(traces: reproduce.Traces) -> None:
    c1, c3 = traces[(1, "NFTSM")], traces[(3, "NFTSM")]
    assert _max_pos_err_after(c3, 15.0) < 0.01
    for sig in ("u_e", "v_e"):
        assert abs(_t(c3, sig) - _t(c1, sig)) < 0.1


def test_the_two_gaps_of_spec_section_6_are_present(traces: reproduce.Traces) -> None:
    """Reported, not hidden (docs/reproduce.md): (a) with the alpha = 0 reading NTSMC's u_e
    time equals NFTSM's (paper: 1.5 s and 1.58 s); (b) case-1 NFTSM v_e settles in about
    1.26 s, far from the paper's 3.6 s."""
    for case in (1, 2):
        assert abs(_t(traces[(case, "NTSMC")], "u_e") - _t(traces[(case, "NFTSM")], "u_e")) < 0.05
    assert _t(traces[(1, "NFTSM")], "v_e") < 0.5 * 3.6


def test_facing_away_tracks_backwards_without_the_guard() -> None:
    """SPEC §4 expects the guard to engage when the vehicle faces away (u_d <= 0); from
    psi0 = pi it does not: u -> u_d < 0 keeps the denominator u_d + M2 a13 u negative and the
    vehicle tracks the line backwards."""
    tr = simulate("nftsm", "paper_case1", "paper_line", init=[0.0, 0.0, math.pi, 0.0, 0.0, 0.0], dt_s=DT)
    assert tr["guard_count"] == 0 and np.all(tr["den"] < 0.0)
    assert abs(tr["u"][-1] + math.hypot(0.5, 0.25)) < 1e-2
    assert _max_pos_err_after(tr, 15.0) < 0.01


def test_reproduce_command_writes_tables_and_figures(tmp_path: Path) -> None:
    assert main(["reproduce", "--out", str(tmp_path), "--dt", str(DT)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"tables.json", "tables.md"} <= names
    pngs = sorted(p for p in tmp_path.iterdir() if p.suffix == ".png")
    assert [p.name for p in pngs] == sorted(f"case{c}_{k}.png" for c in (1, 2, 3)
                                            for k in ("errors", "trajectory", "inputs"))
    for p in pngs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and 5_000 < p.stat().st_size < 200_000
    tab = json.loads((tmp_path / "tables.json").read_text())
    assert tab["protocol"]["dt_s"] == DT
    md = (tmp_path / "tables.md").read_text()
    assert "| u_e | 0.05 | 0.232 | 0.25 | 0.232 | 1.5 |" in md
    # dt 1e-3 against the committed dt 2e-4 tables: convergence times agree within 5 ms
    # (measured: at most 3 ms, on the fast u_e transients)
    committed = json.loads((COMMITTED / "tables.json").read_text())
    for case, entry in committed["cases"].items():
        for ctrl in ("NFTSM", "NTSMC"):
            for sig in ("u_e", "v_e", "x_e", "y_e"):
                for eps, t in entry[ctrl][sig].items():
                    assert abs(tab["cases"][case][ctrl][sig][eps] - t) < 5e-3, (case, ctrl, sig, eps)


def test_committed_tables_regenerate_exactly(tmp_path: Path) -> None:
    """`auv-gym reproduce` at the committed dt gives byte-identical tables."""
    committed = json.loads((COMMITTED / "tables.json").read_text())
    dt = committed["protocol"]["dt_s"]
    assert main(["reproduce", "--out", str(tmp_path), "--dt", repr(dt), "--no-figures"]) == 0
    assert (tmp_path / "tables.json").read_text() == (COMMITTED / "tables.json").read_text()
    assert (tmp_path / "tables.md").read_text() == (COMMITTED / "tables.md").read_text()


def test_docs_quote_the_committed_tables() -> None:
    """docs/reproduce.md quotes Tables 1-2 of the committed tables.md verbatim."""
    doc = (ROOT / "docs" / "reproduce.md").read_text()
    rows = [line for line in (COMMITTED / "tables.md").read_text().splitlines()
            if line.startswith(("| u_e |", "| v_e |")) and line.count("|") == 11]
    assert len(rows) == 4
    for row in rows:
        assert row in doc, row


def test_reproduce_rejects_a_bad_step(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "--out", str(tmp_path), "--dt", "0"]) == 2
    assert "--dt: 0 is out of range: must be in [2e-05, 0.01]" in capsys.readouterr().err
    assert not (tmp_path / "tables.json").exists()
