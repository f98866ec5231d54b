"""The RL protocol (docs/protocol.md): held-out seeds disjoint from training, one budget for
every algorithm, and the script that trains the shipped set (not run for real here)."""

from __future__ import annotations

from pathlib import Path

import pytest
from agents import train_pretrained as script

from heave_gym.envs import ENV_IDS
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
    (run / "model.zip").write_bytes(b"model")
    (run / "metadata.json").write_text("{}")
    with pytest.raises(FileNotFoundError, match=r"evaluations\.json"):
        script.ship(run, target)
    assert not target.exists() and not list(target.parent.glob(".*partial"))
    (run / "evaluations.json").write_text("[]")
    (run / "progress.csv").write_text("time/total_timesteps\n8\n")
    script.ship(run, target)
    assert sorted(p.name for p in target.iterdir()) == [
        "evaluations.json", "metadata.json", "model.zip", "progress.csv"]  # fmt: skip
    assert not list(target.parent.glob(".*partial"))
    with pytest.raises(FileExistsError):
        script.ship(run, target)
