"""The soak script (baselines/soak.py) runs, counts and reports; a short run here, the 5e7-step
one in docs/soak.md."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "baselines" / "soak.py"


def _soak():
    spec = importlib.util.spec_from_file_location("auv_gym_soak", SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["auv_gym_soak"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_a_short_soak_passes_and_reports(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    soak = _soak()
    out = tmp_path / "soak.md"
    rc = soak.main(["--steps", "24000", "--num-envs", "16", "--rebuild-every", "2000", "--bad-every", "20",
                    "--samples", "3", "--out", str(out)])
    text = out.read_text()
    assert rc == 0, text
    assert text.startswith("# Soak test\n") and "**Result: pass.**" in text
    # every configuration ran, bad actions were injected and all rejected, no NaN anywhere
    assert text.count("| 4,000 |") == len(soak.CONFIGS)
    bad = len(soak.CONFIGS) * (4000 // 16 // 20)  # per configuration: 250 vector steps, one bad in 20
    assert f"bad actions rejected {bad} of {bad}" in text
    assert "non-finite observations 0, rewards 0, infos 0; unexpected exceptions 0" in text
    assert soak.rss_mb() > 0
    capsys.readouterr()


def test_soak_fails_on_an_unexpected_exception(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    soak = _soak()
    monkeypatch.setattr(soak, "CONFIGS", [("broken", "auv_gym/Tracking-v0", {"horizon_s": -1.0}),
                                          *soak.CONFIGS[:1]])
    out = tmp_path / "soak.md"
    rc = soak.main(["--steps", "2000", "--num-envs", "4", "--rebuild-every", "1000", "--samples", "2",
                    "--out", str(out)])
    assert rc == 1 and "**Result: FAIL.**" in out.read_text() and "horizon_s" in out.read_text()
