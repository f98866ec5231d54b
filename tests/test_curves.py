"""``heave-gym curves``: the learning-curve figure's data. A run's evaluations are read in step
order with the CPU time of learning continuing over resumed sessions (never stepping back),
and the reference lines are the built-in controllers' means on the run's own evaluation seeds
and env, as single-env episodes of those controllers give them.

Tiny budgets: the kinematic tier, 2 rows, 1 s episodes, 8-unit networks.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")
pytest.importorskip("matplotlib")

from heave_gym.benchmark import curves
from heave_gym.envs import load_scenario
from heave_gym.evaluation import BASELINE, UsageError, builtin_factory
from heave_gym.metrics import episode_metrics, record_episode
from heave_gym.rl import train as training

ENV_ID = "HeaveCrane-ScenarioA-v0"
TINY = {"learning_starts": 16, "batch_size": 16, "buffer_size": 4000, "train_freq": 1,
        "gradient_steps": 1, "policy_kwargs": {"net_arch": [8, 8]}}  # fmt: skip
SEEDS = [500, 501]


@pytest.fixture(scope="module")
def short_scenario(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Scenario A lasting 1 s (50 steps), as a YAML file."""
    path = tmp_path_factory.mktemp("scenario") / "A_short.yaml"
    data = load_scenario("A", overrides={"duration": 1.0}).model_dump(mode="json")
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.fixture(scope="module")
def resumed_run(tmp_path_factory: pytest.TempPathFactory, short_scenario: str) -> Path:
    """A SAC run stopped by its CPU budget and resumed with a larger one (the protocol's
    480 s then 3600 s, scaled down), evaluated every 64 env steps."""
    out = tmp_path_factory.mktemp("runs") / "sac_A_s0"
    common = {"progress_bar": False, "verbose": 0}
    training.train("sac", ENV_ID, timesteps=10**7, seed=0, n_envs=2, out=out,
                   env_kwargs={"model": "kinematic", "scenario": short_scenario},
                   hyperparams=TINY, eval_freq=64, eval_seeds=SEEDS, checkpoint_freq=64,
                   cpu_budget=1.0, **common)  # fmt: skip
    training.train(None, None, out=out, resume=True, cpu_budget=2.0, eval_freq=64, **common)
    return out


def test_a_resumed_run_continues_its_cpu_clock_and_step_count(resumed_run: Path) -> None:
    metadata = json.loads((resumed_run / "metadata.json").read_text())
    first, second = metadata["sessions"]
    assert metadata["status"] == "stopped_by_cpu_budget"
    assert second["timesteps_from"] == first["timesteps_to"] > 0  # the steps continue
    assert 2.0 <= metadata["learning_cpu_time"] < 3.5  # one budget over both sessions
    curve = curves.read_run(resumed_run)
    assert curve.label == "sac_A_s0" and curve.seeds == tuple(SEEDS)
    assert curve.primary_metric == "residual_pendulum_angle_deg"
    assert curve.has_cpu_time
    # the plotted axes: env steps and CPU time both rise from evaluation to evaluation,
    # across the session boundary (the resumed session's first evaluation is after the first
    # session's clock, not from zero)
    assert np.all(np.diff(curve.timesteps) > 0) and np.all(np.diff(curve.cpu_time) > 0)
    boundary = int(np.searchsorted(curve.timesteps, first["timesteps_to"], side="right"))
    assert 0 < boundary < len(curve.timesteps)
    assert curve.cpu_time[boundary] > curve.cpu_time[boundary - 1] >= 1.0 - 0.2
    assert curve.cpu_time[-1] <= metadata["learning_cpu_time"] + 1e-9
    history = json.loads((resumed_run / "evaluations.json").read_text())
    np.testing.assert_array_equal(curve.returns, [h["agent"]["episode_return"] for h in history])


def test_the_reference_lines_are_the_builtins_means_on_the_runs_seeds(
    resumed_run: Path,
) -> None:
    curve = curves.read_run(resumed_run)
    metrics = (curves.RETURN, curve.primary_metric)
    levels = curves.reference_levels(curve.env_id, curve.env_kwargs, curve.seeds, metrics)
    assert set(levels) == {BASELINE, "lqr-kf"}
    for name in curves.REFERENCES:  # single gym.make envs, one episode per seed
        rows = []
        for seed in curve.seeds:
            env = gym.make(curve.env_id, **curve.env_kwargs)
            rows.append(episode_metrics(record_episode(env, builtin_factory(name)(env), seed)))
        for metric in metrics:
            expected = np.mean([getattr(row, metric) for row in rows])
            assert levels[name][metric] == pytest.approx(expected, rel=1e-9), (name, metric)
    # the training logged the same baseline on the same seeds
    np.testing.assert_allclose(curve.logged_baseline, levels[BASELINE][curves.RETURN])
    assert levels["lqr-kf"][curves.RETURN] != levels[BASELINE][curves.RETURN]


def test_the_command_draws_two_rows_per_env_and_refuses_a_folder_without_a_run(
    resumed_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from matplotlib import image

    out = tmp_path / "fig" / "curves.png"
    assert curves.main([str(resumed_run), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "sac_A_s0:" in printed and "lqr-kf" in printed and f"wrote {out}" in printed
    pixels = image.imread(out)
    assert pixels.shape[0] > 0.5 * pixels.shape[1]  # two rows: return, primary metric
    assert len(np.unique(pixels.reshape(-1, pixels.shape[2]).round(2), axis=0)) > 20
    empty = tmp_path / "empty"
    empty.mkdir()
    assert curves.main([str(empty), "--out", str(out)]) == 2
    assert "no metadata.json (not a heave-gym train run)" in capsys.readouterr().err


def test_a_log_without_cpu_time_is_drawn_against_steps_only(resumed_run: Path) -> None:
    history = json.loads((resumed_run / "evaluations.json").read_text())
    for record in history:
        record.pop("learning_cpu_time")
    (resumed_run.parent / "old").mkdir(exist_ok=True)
    old = resumed_run.parent / "old"
    (old / "evaluations.json").write_text(json.dumps(history[::-1]))  # any order on disk
    (old / "metadata.json").write_text((resumed_run / "metadata.json").read_text())
    curve = curves.read_run(old)
    assert not curve.has_cpu_time and np.all(np.diff(curve.timesteps) > 0)
    with pytest.raises(UsageError, match="no evaluation recorded yet"):
        (old / "evaluations.json").write_text("[]")
        curves.read_run(old)


def _logged_run(folder: Path, cpu: list[float], returns: list[float]) -> curves.RunCurve:
    """A run folder whose evaluations are ``returns`` at CPU times ``cpu`` (s), read back."""
    folder.mkdir(parents=True)
    (folder / "metadata.json").write_text(json.dumps({"env_id": ENV_ID, "eval_seeds": SEEDS}))
    history = [{"timesteps": 100 * k, "learning_cpu_time": c,
                "agent": {"episode_return": r, "residual_pendulum_angle_deg": 0.01},
                "analytic": {"episode_return": 9.0, "residual_pendulum_angle_deg": 0.01}}
               for k, (c, r) in enumerate(zip(cpu, returns, strict=True))]  # fmt: skip
    (folder / "evaluations.json").write_text(json.dumps(history))
    return curves.read_run(folder)


def test_the_table_compares_policies_at_equal_cpu_time(tmp_path: Path) -> None:
    """Each run's model at t is its last evaluation by t, its best so far the maximum by t;
    the runs ``<name>_s<k>`` are averaged per policy."""
    runs = [_logged_run(tmp_path / "fast_A_s0", [0, 10, 20], [1.0, 5.0, 3.0]),
            _logged_run(tmp_path / "fast_A_s1", [0, 15, 30], [1.0, 2.0, 8.0]),
            _logged_run(tmp_path / "slow_A_s0", [0, 25], [0.0, 4.0])]  # fmt: skip
    rows = {(row["policy"], row["cpu_time"]): row for row in curves.curve_table(runs, [12, 20])}
    fast = rows["fast_A", 12]
    assert fast["runs"] == 2 and fast["return"] == 3.0 and fast["best_return"] == 3.0
    fast = rows["fast_A", 20]
    assert (fast["return"], fast["return_min"], fast["return_max"]) == (2.5, 2.0, 3.0)
    assert fast["best_return"] == 3.5  # (5 + 2) / 2: s0 keeps its 5 from 10 s
    assert rows["slow_A", 20]["return"] == 0.0 and rows["slow_A", 20]["runs"] == 1
    with pytest.raises(UsageError, match="--at -1"):
        curves.curve_table(runs, [-1.0])
