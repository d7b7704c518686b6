"""The training pipeline: smoke runs of PPO and SAC on the native vector env, resume,
seeded reproducibility, and scoring of the shipped agents."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

import auv_gym.train as train_mod
from auv_gym import agents
from auv_gym.benchmark import load_policy, run_benchmark
from auv_gym.benchmark.policies import run_record, sb3_algorithm, vecnormalize_path
from auv_gym.train import latest_checkpoint, train


def _params(path: Path) -> list:
    import stable_baselines3
    import torch

    # a checkpoint's run record is the run folder's, above checkpoints/
    record = path.parent / "run.json" if path.parent.name != "checkpoints" else path.parent.parent / "run.json"
    algo = json.loads(record.read_text())["algo"].upper()
    model = getattr(stable_baselines3, algo).load(str(path), device="cpu")
    return [p.detach().clone() for p in model.policy.parameters()] if isinstance(model.policy, torch.nn.Module) else []


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_smoke_train_and_score(algo: str, tmp_path: Path) -> None:
    out = tmp_path / algo
    rec = train(algo, None, 3000, seed=0, out=out, progress=False, tensorboard=False, eval_enabled=False,
                checkpoint_every=1000)
    assert rec["timesteps"] >= 3000 and (out / "model.zip").is_file() and (out / "vecnormalize.pkl").is_file()
    # no --config: the package's config, recorded by its place in the package
    assert rec["config_file"] == f"auv_gym/configs/{algo}.toml"
    # SB3's CheckpointCallback: every 1000 steps in whole vector steps (992 steps for PPO's 16
    # envs), the VecNormalize statistics beside each model
    n_envs = int(rec["config"]["vec"]["n_envs"])
    period = 1000 // n_envs * n_envs
    zips = sorted((out / "checkpoints").glob("model_*_steps.zip"), key=lambda p: int(p.name.split("_")[1]))
    assert [p.name for p in zips[:3]] == [f"model_{k * period}_steps.zip" for k in (1, 2, 3)]
    assert all((out / "checkpoints" / p.name.replace("model_", "model_vecnormalize_").replace(".zip", ".pkl")).is_file()
               for p in zips)
    res = run_benchmark([str(out / "model.zip")], scenarios=["paper_line", "circle_calm"], episodes=2,
                        progress=False)
    assert math.isfinite(res.scores[algo]["suite_score"])


@pytest.mark.slow
def test_training_is_seeded_and_reproducible(tmp_path: Path) -> None:
    import torch

    a = train("ppo", None, 2048, seed=3, out=tmp_path / "a", progress=False, tensorboard=False, eval_enabled=False)
    b = train("ppo", None, 2048, seed=3, out=tmp_path / "b", progress=False, tensorboard=False, eval_enabled=False)
    assert a["timesteps"] == b["timesteps"]
    pa, pb = _params(tmp_path / "a" / "model.zip"), _params(tmp_path / "b" / "model.zip")
    assert pa and all(torch.equal(x, y) for x, y in zip(pa, pb, strict=True))


@pytest.mark.slow
def test_resume_continues_from_the_newest_checkpoint(tmp_path: Path) -> None:
    out = tmp_path / "r"
    train("ppo", None, 4096, seed=1, out=out, progress=False, tensorboard=False, eval_enabled=False,
          checkpoint_every=2048)
    assert latest_checkpoint(out) == (out / "checkpoints" / "model_4096_steps.zip",
                                      out / "checkpoints" / "model_vecnormalize_4096_steps.pkl")
    rec = train("ppo", None, 8192, seed=1, out=out, resume=True, progress=False, tensorboard=False,
                eval_enabled=False, checkpoint_every=2048)
    assert rec["resumed_from"] == str(out / "checkpoints" / "model_4096_steps.zip") and rec["timesteps"] >= 8192
    # the resumed run checkpoints on from where it was, the SB3 way
    assert latest_checkpoint(out) == (out / "checkpoints" / "model_8192_steps.zip",
                                      out / "checkpoints" / "model_vecnormalize_8192_steps.pkl")
    # a checkpoint scores with its own statistics and the run record's algorithm
    spec = load_policy(str(out / "checkpoints" / "model_8192_steps.zip"))
    assert math.isfinite(run_benchmark([spec], scenarios=["paper_line"], episodes=1, progress=False)
                         .scores[spec.name]["suite_score"])


@pytest.mark.slow
def test_a_resumed_sac_run_goes_on_with_its_replay_buffer(tmp_path: Path, capsys) -> None:
    from stable_baselines3.common.save_util import load_from_pkl

    cfg = tmp_path / "sac_small.toml"
    cfg.write_text(train_mod.default_config_path("sac").read_text()
                   .replace("buffer_size = 300_000", "buffer_size = 20_000")
                   .replace("learning_starts = 5_000", "learning_starts = 256"))
    out = tmp_path / "r"

    def buffers() -> list[str]:
        return sorted(p.name for p in (out / "checkpoints").glob("model_replay_buffer_*_steps.pkl"))

    train("sac", None, 2000, seed=0, out=out, config=cfg, progress=False, tensorboard=False, eval_enabled=False,
          checkpoint_every=1000)
    # only the newest checkpoint keeps its buffer: 250 vector steps of 8 envs, less the last one
    # (SB3 calls the callbacks before it stores a step's transitions)
    assert buffers() == ["model_replay_buffer_2000_steps.pkl"]
    assert load_from_pkl(out / "checkpoints" / buffers()[0]).size() == 249
    rec = train("sac", None, 4000, seed=0, out=out, config=cfg, resume=True, progress=False, tensorboard=False,
                eval_enabled=False, checkpoint_every=1000)
    assert rec["resumed_replay_buffer"] == str(out / "checkpoints" / "model_replay_buffer_2000_steps.pkl")
    assert buffers() == ["model_replay_buffer_4000_steps.pkl"]
    # the transitions of before the resume are still in it (from an empty buffer: 249)
    assert load_from_pkl(out / "checkpoints" / buffers()[0]).size() == 249 + 249
    # a checkpoint without its buffer (older runs) resumes with a warning, from an empty one
    for p in (out / "checkpoints").glob("model_replay_buffer_*"):
        p.unlink()
    rec = train("sac", None, 5000, seed=0, out=out, config=cfg, resume=True, progress=False, tensorboard=False,
                eval_enabled=False, checkpoint_every=1000)
    assert rec["resumed_replay_buffer"] is None
    assert "no replay buffer beside it; SAC goes on from an empty one" in capsys.readouterr().err
    assert load_from_pkl(out / "checkpoints" / buffers()[0]).size() == 124


def test_shipped_agents_load_and_score() -> None:
    # every agent of the registry, on one scenario (tests/test_package.py checks each one alone)
    names = agents.names()
    assert names, "no shipped agents in auv_gym/agents"
    res = run_benchmark([agents.load(n) for n in names], scenarios=["paper_line"], progress=False)
    for n in names:
        assert math.isfinite(res.scores[n]["suite_score"])
        run = agents.info(n)
        assert run["timesteps"] > 0 and run["hardware"]["cpu"]


def test_bad_config(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('version = 1\nalgo = "dqn"\nenv = "x"\n[vec]\n[hyperparameters]\n')
    with pytest.raises(ValueError, match="algo"):
        train("ppo", None, 10, seed=0, out=tmp_path / "o", config=bad, progress=False)


def test_checkpoints_come_from_sb3s_callback_once_per_period(tmp_path: Path) -> None:
    """`--checkpoint-every N` is SB3's CheckpointCallback every N // n_envs vector steps (at
    least one), saving the VecNormalize statistics too, into checkpoints/."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.callbacks import CheckpointCallback

    cbs = train_mod.make_callbacks(tmp_path, {"algo": "ppo"}, 1000, 16).callbacks
    (ck,) = [c for c in cbs if isinstance(c, CheckpointCallback)]
    assert (ck.save_freq, ck.save_path, ck.name_prefix, ck.save_vecnormalize) == (
        62, str(tmp_path / "checkpoints"), "model", True)
    assert not ck.save_replay_buffer  # PPO has none
    (ck,) = [c for c in train_mod.make_callbacks(tmp_path, {}, 5, 16).callbacks if isinstance(c, CheckpointCallback)]
    assert ck.save_freq == 1
    (ck,) = [c for c in train_mod.make_callbacks(tmp_path, {"algo": "sac"}, 1000, 8).callbacks
             if isinstance(c, CheckpointCallback)]
    assert ck.save_replay_buffer and ck.save_freq == 125


def test_resume_finds_the_newest_checkpoint_by_step_count(tmp_path: Path) -> None:
    assert latest_checkpoint(tmp_path) is None
    ck = tmp_path / "checkpoints"
    ck.mkdir()
    for n in (999, 1000, 20):
        (ck / f"model_{n}_steps.zip").write_bytes(b"")
    (ck / "model_vecnormalize_1000_steps.pkl").write_bytes(b"")
    (ck / "model_5000_steps.zip.tmp").write_bytes(b"")  # not a checkpoint
    assert latest_checkpoint(tmp_path) == (ck / "model_1000_steps.zip", ck / "model_vecnormalize_1000_steps.pkl")
    # a run folder of an earlier version: checkpoints/step_<n>/model.zip
    (ck / "step_000002000").mkdir()
    (ck / "step_000002000" / "model.zip").write_bytes(b"")
    assert latest_checkpoint(tmp_path) == (ck / "step_000002000" / "model.zip",
                                           ck / "step_000002000" / "vecnormalize.pkl")


def test_the_algorithm_comes_from_the_run_record(tmp_path: Path) -> None:
    src = agents.path("sac_seed0")
    assert json.loads((src / "run.json").read_text())["algo"] == "sac"
    assert sb3_algorithm(src / "model.zip") == "SAC"
    # a bare .zip, without a run record: told from the archive
    bare = tmp_path / "bare" / "agent.zip"
    bare.parent.mkdir()
    shutil.copy(src / "model.zip", bare)
    assert run_record(bare) is None and sb3_algorithm(bare) == "SAC"
    # with a run record, the record decides (it is not a guess from the archive's keys)
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    shutil.copy(src / "model.zip", run / "checkpoints" / "model_10_steps.zip")
    (run / "run.json").write_text(json.dumps({"algo": "td3"}))
    assert run_record(run / "checkpoints" / "model_10_steps.zip") == run / "run.json"
    assert sb3_algorithm(run / "checkpoints" / "model_10_steps.zip") == "TD3"
    (run / "run.json").write_text(json.dumps({"algo": "dqn"}))
    with pytest.raises(ValueError, match=r"run\.json: invalid algo = 'dqn'"):
        sb3_algorithm(run / "checkpoints" / "model_10_steps.zip")


def test_a_checkpoint_takes_the_statistics_saved_beside_it(tmp_path: Path) -> None:
    (tmp_path / "model_vecnormalize_10_steps.pkl").write_bytes(b"")
    assert vecnormalize_path(tmp_path / "model_10_steps.zip") == tmp_path / "model_vecnormalize_10_steps.pkl"
    assert vecnormalize_path(tmp_path / "model_11_steps.zip") == tmp_path / "vecnormalize.pkl"
    assert vecnormalize_path(tmp_path / "model.zip") == tmp_path / "vecnormalize.pkl"


def test_train_rejects_bad_counts_as_a_library(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    with pytest.raises(ValueError, match="checkpoint_every = 0"):
        train("ppo", None, 100, seed=0, out=tmp_path, checkpoint_every=0, progress=False)
    with pytest.raises(ValueError, match="timesteps = 0"):
        train("ppo", None, 0, seed=0, out=tmp_path, progress=False)


@pytest.mark.parametrize("threads", [0, 2.0, True, 1000])
def test_invalid_torch_threads_is_rejected_before_training(threads: object, tmp_path: Path) -> None:
    cfg = tmp_path / "ppo.toml"
    text = (Path(train_mod.__file__).parent / "configs" / "ppo.toml").read_text()
    cfg.write_text(text.replace("threads = 1", f"threads = {str(threads).lower()}"))
    with pytest.raises(ValueError, match=r"torch\.threads"):
        train("ppo", None, 64, seed=0, out=tmp_path / "r", config=cfg, progress=False, tensorboard=False)
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_periodic_evaluation_on_validation_seeds_records_the_training_time(tmp_path: Path) -> None:
    cfg = tmp_path / "ppo.toml"
    text = (Path(train_mod.__file__).parent / "configs" / "ppo.toml").read_text()
    head, _, _ = text.partition("[eval]")
    cfg.write_text(head + '[eval]\nsuite = "v0-validation"\nevery_steps = 4096\nepisodes = 1\n'
                   'scenarios = ["paper_line", "random_calm"]\n')
    # PPO collects 4096 transitions, then updates: the evaluations come before and after the
    # first update
    rec = train("ppo", None, 8192, seed=0, out=tmp_path / "r", config=cfg, progress=False, tensorboard=False)
    lines = (tmp_path / "r" / "evaluations.csv").read_text().splitlines()
    assert lines[0] == "timesteps,heldout_score,heldout_rms_error_m,wall_time_s,suite"
    rows = [line.split(",") for line in lines[1:]]
    assert [int(r[0]) for r in rows] == [4096, 8192] and all(r[4] == "v0-validation" for r in rows)
    # the training time so far, the evaluations' own time left out
    walls = [float(r[3]) for r in rows]
    assert 0 < walls[0] < walls[1] <= rec["wall_time_s"] and all(math.isfinite(float(r[1])) for r in rows)


def _curriculum_config(tmp_path: Path, stages: str) -> Path:
    """The shipped ppo.toml with ``stages`` appended (``[[curriculum]]`` tables; a top-level key
    goes before the file's tables)."""
    cfg = tmp_path / "curriculum.toml"
    text = (Path(train_mod.__file__).parent / "configs" / "ppo.toml").read_text()
    cfg.write_text(text + "\n" + stages if stages.startswith("[[") else stages + text)
    return cfg


def test_stage_env_kwargs_update_the_previous_stage_key_by_key() -> None:
    cfg = {"env_kwargs": {"horizon_s": 20.0, "init": "random"},
           "curriculum": [{"from_steps": 10, "env_kwargs": {"init": "paper"}},
                          {"from_steps": 30, "env_kwargs": {"horizon_s": 30.0}}]}
    assert train_mod.stage_env_kwargs(cfg) == [
        (0, {"horizon_s": 20.0, "init": "random"}),
        (10, {"horizon_s": 20.0, "init": "paper"}),
        (30, {"horizon_s": 30.0, "init": "paper"}),
    ]
    assert train_mod.stage_env_kwargs({}) == [(0, {})]
    # stage 0 is the run's seed; the later stages' envs get streams of their own
    seeds = [train_mod.stage_seed(7, k) for k in range(3)]
    assert seeds[0] == 7 and len(set(seeds)) == 3 and seeds == [train_mod.stage_seed(7, k) for k in range(3)]


@pytest.mark.parametrize(("stages", "match"), [
    ("[[curriculum]]\nfrom_steps = 0\nenv_kwargs = {horizon_s = 10.0}\n",
     r"invalid curriculum\[0\]\.from_steps = 0: must be a whole number of steps in \[1, "),
    ("[[curriculum]]\nfrom_steps = 100\nenv_kwargs = {horizon_s = 10.0}\n"
     "[[curriculum]]\nfrom_steps = 100\nenv_kwargs = {horizon_s = 20.0}\n",
     r"invalid curriculum\[1\]\.from_steps = 100: must be a whole number of steps in \[101, "),
    ("[[curriculum]]\nfrom_steps = 1.5e6\nenv_kwargs = {horizon_s = 10.0}\n",
     r"curriculum\[0\]\.from_steps = 1500000\.0"),
    ("[[curriculum]]\nfrom_steps = 100\n", r"invalid curriculum\[0\]\.env_kwargs = None: expected a non-empty table"),
    ("[[curriculum]]\nfrom_steps = 100\nenv_kwargs = {}\nsteps = 3\n", r"unknown key curriculum\[0\]\.steps"),
    ("curriculum = 3\n", r"invalid curriculum = 3: expected one or more \[\[curriculum\]\] tables"),
])
def test_a_bad_curriculum_is_rejected_naming_the_field(tmp_path: Path, stages: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        train_mod.load_config(_curriculum_config(tmp_path, stages))


def test_a_bad_stage_env_fails_before_training(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    cfg = _curriculum_config(tmp_path, "[[curriculum]]\nfrom_steps = 100\n"
                                       'env_kwargs = {init = {kind = "random", heading_offset_max_rad = -1.0}}\n')
    with pytest.raises(ValueError,
                       match=r"curriculum\[0\]\.env_kwargs \(the stage's env\): .*init\.heading_offset_max_rad"):
        train("ppo", None, 4096, seed=0, out=tmp_path / "r", config=cfg, progress=False, tensorboard=False,
              eval_enabled=False)
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_a_curriculum_switches_the_training_env_at_its_stages(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    import torch

    stages = ("[[curriculum]]\nfrom_steps = 4096\n"
              'env_kwargs = {init = {kind = "random", heading_offset_max_rad = 1.5}}\n')
    cfg = _curriculum_config(tmp_path, stages)
    made: list[tuple[int, int, dict]] = []
    make = train_mod.make_vec_env

    def spy(env_id: str, n_envs: int, seed: int, env_kwargs: dict, *a: object, **k: object) -> object:
        made.append((n_envs, seed, env_kwargs))
        return make(env_id, n_envs, seed, env_kwargs, *a, **k)  # type: ignore[arg-type]

    monkeypatch.setattr(train_mod, "make_vec_env", spy)
    base = train_mod.load_config(cfg)["env_kwargs"]
    stage1 = {**base, "init": {"kind": "random", "heading_offset_max_rad": 1.5}}
    rec = train("ppo", None, 12288, seed=4, out=tmp_path / "c", config=cfg, progress=False, tensorboard=False,
                eval_enabled=False, checkpoint_every=4096)
    n = int(rec["config"]["vec"]["n_envs"])
    # the stage's env is checked first (one env), then stage 0's env trains and, from the first
    # update at or past 4096 steps (PPO updates every 4096), stage 1's, with a seed of its own
    assert made == [(1, 4, stage1), (n, 4, base), (n, train_mod.stage_seed(4, 1), stage1)]
    assert rec["curriculum_stages_started"] == [{"stage": 1, "from_steps": 4096, "started_at_steps": 4096}]
    assert rec["timesteps"] == 12288
    # up to the switch, the run is a plain run of the first stage's config, bit for bit: the
    # checkpoint at 8192 steps (saved while the second rollout is collected) holds the
    # parameters of the first update
    plain = tmp_path / "plain.toml"
    plain.write_text((Path(train_mod.__file__).parent / "configs" / "ppo.toml").read_text())
    monkeypatch.setattr(train_mod, "make_vec_env", make)
    train("ppo", None, 4096, seed=4, out=tmp_path / "p", config=plain, progress=False, tensorboard=False,
          eval_enabled=False)
    pa = _params(tmp_path / "p" / "model.zip")
    pc = _params(tmp_path / "c" / "checkpoints" / "model_8192_steps.zip")
    assert pa and all(torch.equal(x, y) for x, y in zip(pa, pc, strict=True))
    # and after it, not: the second stage trained on
    pe = _params(tmp_path / "c" / "model.zip")
    assert not all(torch.equal(x, y) for x, y in zip(pa, pe, strict=True))
    # a resumed run goes on in the stage of its checkpoint
    monkeypatch.setattr(train_mod, "make_vec_env", spy)
    made.clear()
    rec = train("ppo", None, 16384, seed=4, out=tmp_path / "c", config=cfg, resume=True, progress=False,
                tensorboard=False, eval_enabled=False, checkpoint_every=4096)
    assert made[1:] == [(n, train_mod.stage_seed(4, 1), stage1)] and rec["curriculum_stages_started"] == []
