"""auv-gym robustness: factor parsing, the sweep, its outputs, graceful degradation."""

from __future__ import annotations

import json

import pytest

from auv_gym.cli import main
from auv_gym.robustness import parse_factor, sweep


def test_parse_factor() -> None:
    f = parse_factor("disturbance=0:2:5")
    assert f.name == "disturbance" and f.values == (0.0, 0.5, 1.0, 1.5, 2.0)
    assert parse_factor("mass_scale=0.9,1.1").values == (0.9, 1.1)
    for bad in ("wind=0:1:3", "disturbance", "disturbance=0:1:0", "disturbance=a,b", "disturbance=0,inf"):
        with pytest.raises(ValueError):
            parse_factor(bad)


def test_nominal_controllers_degrade_gracefully_over_the_documented_range() -> None:
    # Documented range: up to the paper's disturbance (scale 1) and +-30 % damping mismatch.
    study = sweep(["nftsm", "ntsmc"], [parse_factor("disturbance=0,1"), parse_factor("damping_scale=0.7,1.3")],
                  episodes=4, progress=False)
    # graceful: no episode diverges or loses track, and the mean RMS error stays within 10 % of the
    # 5 m termination distance (measured: 0.19 m nominal, at most 0.29 m at the corners)
    for r in study["rows"]:
        assert r["diverged_fraction"] == 0.0 and r["lost_fraction"] == 0.0, r
        assert r["rms_error_m"]["mean"] < 0.5, r
    # more disturbance never helps the mean error (same seeds)
    for pol in study["policies"]:
        for d in (0.7, 1.3):
            e0, e1 = (next(r for r in study["rows"]
                           if r["policy"] == pol and r["disturbance"] == x and r["damping_scale"] == d) for x in (0, 1))
            assert e1["rms_error_m"]["mean"] >= e0["rms_error_m"]["mean"]


def test_sweep_is_reproducible() -> None:
    a = sweep(["nftsm"], [parse_factor("mass_scale=0.8,1.2")], episodes=2, progress=False)
    b = sweep(["nftsm"], [parse_factor("mass_scale=0.8,1.2")], episodes=2, progress=False)
    assert json.dumps(a) == json.dumps(b)


def test_cli_writes_tables_and_plots(tmp_path, capsys) -> None:
    out = tmp_path / "r"
    assert main(["robustness", "--factor", "disturbance=0:1:3", "--episodes", "2", "--out", str(out),
                 "--no-progress"]) == 0
    for f in ("robustness.json", "robustness.csv", "robustness.md", "robustness_disturbance.png"):
        assert (out / f).stat().st_size > 100
    assert main(["robustness", "--factor", "disturbance=0:1:2", "--factor", "mass_scale=0.9,1.1", "--episodes", "1",
                 "--out", str(out), "--no-progress"]) == 0
    assert (out / "robustness_disturbance_mass_scale.png").is_file()
    assert main(["robustness", "--factor", "bogus=0:1:2", "--out", str(out), "--no-progress"]) == 2
    assert "unknown factor" in capsys.readouterr().err


def test_randomisation_factors_act_on_the_plant_the_sensors_and_the_actuators() -> None:
    # each new factor moves the NFTSM's error the expected way on the same seeds, and the
    # documented range (current up to 0.2 m/s, noise up to 2x the dr preset, one step of delay,
    # 0.1 s lag) degrades gracefully
    grids = {"current_speed": (0.0, 0.2), "noise_scale": (0.0, 2.0), "delay_steps": (0.0, 1.0), "lag_tau_s": (0.0, 0.1)}
    for name, (lo, hi) in grids.items():
        study = sweep(["nftsm"], [parse_factor(f"{name}={lo},{hi}")], episodes=4, progress=False)
        e0, e1 = (r["rms_error_m"]["mean"] for r in study["rows"])
        assert e1 > e0, (name, e0, e1)
        for r in study["rows"]:
            assert r["diverged_fraction"] == 0.0 and r["lost_fraction"] == 0.0, (name, r)
            assert r["rms_error_m"]["mean"] < 0.5, (name, r)
    with pytest.raises(ValueError, match="whole number"):
        sweep(["nftsm"], [parse_factor("delay_steps=0,1.5")], episodes=1, progress=False)


def test_base_randomisation_is_applied_at_every_point_and_recorded() -> None:
    plain = sweep(["nftsm"], [parse_factor("mass_scale=1.0")], episodes=2, progress=False)
    dr = sweep(["nftsm"], [parse_factor("mass_scale=1.0")], episodes=2, progress=False, randomization="dr")
    assert plain["randomization"] is None and dr["randomization"]["actuator"]["delay_steps"] == 1
    assert dr["rows"][0]["rms_error_m"]["mean"] != plain["rows"][0]["rms_error_m"]["mean"]


def test_the_committed_mass_study_regenerates_exactly(tmp_path) -> None:
    # baselines/robustness_reference.sh regenerates every committed study; the smallest is
    # rerun here with the shipped agents and must match the committed table bit for bit, on any
    # x86-64 host: the env and the controllers are the same bits on every SIMD level
    # (tests/test_stream_bits.py), and the agents act through the portable inference
    # (auv_gym.benchmark.policies.portable_network), not torch's float32 kernels, whose
    # rounding differs between AVX2 and AVX-512 (before it, an AMD EPYC host moved the agents'
    # metrics by up to 2.6e-4 relative from the AVX-512 host's record).
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    committed = json.loads((root / "baselines/results/robustness/mass/robustness.json").read_text())
    assert committed["agent_inference"] == "portable"
    policies = ["nftsm", "ntsmc", "ppo_seed1", "ppo_dr_seed0", "ppo_v1_seed0", "ppo_dr_v1_seed0",
                "ppo_v3_seed0", "ppo_dr_v3_seed0", "ppo_wide_v3_seed0", "ppo_circles_v3_seed0",
                "ppo_curriculum_v3_seed0", "sac_v1_seed0", "sac_v3_seed0", "sac_circles_v3_seed0"]
    study = sweep(policies, [parse_factor("mass_scale=0.7:1.3:7")], episodes=8, progress=False)
    rows, want = study["rows"], committed["rows"]
    assert len(rows) == len(want) == 7 * len(policies)
    assert {r["policy"] for r in rows} >= {"NFTSM", "NTSMC"}
    for got, row in zip(rows, want, strict=True):
        assert got == row, (got, row)
