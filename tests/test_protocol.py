"""The RL protocol (docs/protocol.md): held-out seeds disjoint from training, one budget for
every algorithm, and the script that trains the shipped set (run here only on a 64-step
smoke run, locally and on a local Ray)."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

import pytest
import yaml
from agents import train_pretrained as script

from heave_gym.envs import ENV_IDS, load_scenario
from heave_gym.evaluation import EVALUATION_SEEDS, HELD_OUT_SEEDS, TRAIN_EVAL_SEEDS, UsageError
from heave_gym.rl import hyperparameters as hp
from heave_gym.rl.train import _check_seeds

ALGORITHMS = ("ppo", "sac", "td3", "tqc")


def test_at_least_twenty_held_out_seeds_never_used_in_training() -> None:
    assert len(set(HELD_OUT_SEEDS)) >= 20
    assert set(EVALUATION_SEEDS) <= set(HELD_OUT_SEEDS)
    assert not set(TRAIN_EVAL_SEEDS) & set(HELD_OUT_SEEDS)
    for algo in ALGORITHMS:
        for env_id in ENV_IDS.values():
            n_envs = int(hp.load_hyperparameters(algo, env_id)["n_envs"])
            for seed in script.SEEDS:
                rows = set(range(seed, seed + n_envs))
                assert not rows & set(HELD_OUT_SEEDS), (algo, env_id, seed)
                assert not rows & set(TRAIN_EVAL_SEEDS), (algo, env_id, seed)
                _check_seeds(seed, n_envs, TRAIN_EVAL_SEEDS)  # what `heave-gym train` checks


def test_training_refuses_rows_or_evaluations_on_held_out_seeds() -> None:
    last = HELD_OUT_SEEDS[-1]  # beyond the benchmark's five default seeds
    with pytest.raises(UsageError, match="held-out"):
        _check_seeds(last - 3, 4, TRAIN_EVAL_SEEDS)
    with pytest.raises(UsageError, match="held-out"):
        _check_seeds(0, 4, [last])


def test_one_env_step_cap_for_every_algorithm() -> None:
    caps = {hp.load_hyperparameters(algo, env_id)["n_timesteps"]
            for algo in ALGORITHMS for env_id in ENV_IDS.values()}  # fmt: skip
    assert len(caps) == 1, caps


def test_the_shipped_set_is_three_seeds_of_each_agent(tmp_path: Path) -> None:
    jobs = script.missing(tmp_path)
    names = [job.name for job in jobs]
    assert len(names) == len(script.SHIPPED) * 3 == len(set(names))
    assert {"sac_A_s0", "ppo_C_s2", "sac_residual_SeaState_s1"} <= set(names)
    (tmp_path / "sac_A_s0").mkdir()  # shipped already: not trained again
    assert "sac_A_s0" not in [job.name for job in script.missing(tmp_path)]


def test_command_is_single_threaded_under_the_budget_and_resumes(tmp_path: Path) -> None:
    job = script.Job("sac", "SeaState", 1, {"action_mode": "residual"})
    args = script.command(job, runs=tmp_path)
    assert args[args.index("--cpu-budget") + 1] == "480" and "--time-limit" not in args
    assert args[args.index("--threads") + 1] == "1"
    assert args[args.index("--seed") + 1] == "1"
    assert args[args.index("--env") + 1] == "HeaveCrane-SeaState-v0"
    assert "action_mode=residual" in args and "--resume" not in args
    # the recorded command names no folder of this machine: paths relative to the checkout
    assert args[1] == "agents/train.py"
    assert not Path(args[args.index("--out") + 1]).is_absolute()
    (tmp_path / job.name / "checkpoints").mkdir(parents=True)
    (tmp_path / job.name / "checkpoints" / "model_800_steps.zip").write_bytes(b"zip")
    assert "--resume" in script.command(job, runs=tmp_path)


def test_ship_is_whole_or_nothing(tmp_path: Path) -> None:
    run, target = tmp_path / "run", tmp_path / "pretrained" / "sac_A_s0"
    run.mkdir()
    (run / "model.zip").write_bytes(b"final model")
    best = {"timesteps": 4, "learning_cpu_time": 1.5}
    (run / "metadata.json").write_text(json.dumps({"best_evaluation": best}))
    (run / "evaluations.json").write_text("[]")
    with pytest.raises(FileNotFoundError, match=r"best_model\.zip"):
        script.ship(run, target)  # an SB3 agent ships its run's best model
    assert not target.exists() and not list(target.parent.glob(".*partial"))
    (run / "best_model.zip").write_bytes(b"best model")
    (run / "evaluations.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"evaluations\.json"):
        script.ship(run, target)
    assert not target.exists() and not list(target.parent.glob(".*partial"))
    (run / "evaluations.json").write_text("[]")
    (run / "progress.csv").write_text("time/total_timesteps\n8\n")
    script.ship(run, target)
    assert sorted(p.name for p in target.iterdir()) == [
        "evaluations.json", "metadata.json", "model.zip", "progress.csv"]  # fmt: skip
    assert (target / "model.zip").read_bytes() == b"best model"
    shipped = json.loads((target / "metadata.json").read_text())["shipped_model"]
    assert shipped["file"] == "best_model.zip" and shipped["timesteps"] == 4
    assert json.loads((run / "metadata.json").read_text()) == {"best_evaluation": best}
    assert not list(target.parent.glob(".*partial"))
    with pytest.raises(FileExistsError):
        script.ship(run, target)


def _tiny_shipped_set(tmp_path: Path, executor: str) -> tuple[int, Path]:
    """``run_all`` of one 64-step kinematic PPO run of the shipped set's kind on a 1 s
    scenario A, into ``tmp_path``; the failures and the shipped folder."""
    tmp_path.mkdir()
    scenario = tmp_path / "A_short.yaml"
    data = load_scenario("A", overrides={"duration": 1.0}).model_dump(mode="json")
    scenario.write_text(yaml.safe_dump(data))
    job = script.Job("ppo", "A", 0, {"model": "kinematic", "scenario": str(scenario)})
    extra = ["--timesteps", "64", "--n-envs", "2", "--eval-freq", "0", "--eval-seeds", "501",
             "--hyperparams", "n_steps=32", "batch_size=32", "n_epochs=1"]  # fmt: skip
    failed = script.run_all([job], 1, 3600.0, executor=executor, runs=tmp_path / "runs",
                            pretrained=tmp_path / "pretrained", extra=extra)  # fmt: skip
    return failed, tmp_path / "pretrained" / job.name


def _policy_weights(model_zip: Path) -> dict[str, Any]:
    import torch

    with zipfile.ZipFile(model_zip) as archive, archive.open("policy.pth") as stream:
        return torch.load(io.BytesIO(stream.read()), weights_only=True)


def test_the_shipped_set_trains_on_ray_as_locally(tmp_path: Path) -> None:
    """``agents/train_pretrained.py --executor ray``: each run a Ray task (a local Ray here),
    shipped as it finishes, with the same weights as the local executor's run."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("ray", reason="Ray is not installed (extra distributed)")
    failed_local, local = _tiny_shipped_set(tmp_path / "local", "local")
    failed_ray, remote = _tiny_shipped_set(tmp_path / "ray", "ray")
    assert failed_local == failed_ray == 0
    for folder in (local, remote):
        assert {"model.zip", "metadata.json", "evaluations.json"} <= {
            p.name for p in folder.iterdir()}  # fmt: skip
        metadata = json.loads((folder / "metadata.json").read_text())
        assert metadata["status"] == "finished" and metadata["timesteps_done"] == 64
        assert metadata["torch_threads"] == 1
    weights_local, weights_ray = _policy_weights(local / "model.zip"), _policy_weights(
        remote / "model.zip")  # fmt: skip
    assert weights_local.keys() == weights_ray.keys()
    for name, tensor in weights_local.items():
        assert bool((tensor == weights_ray[name]).all()), name
