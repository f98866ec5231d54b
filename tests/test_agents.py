"""Training and evaluation scripts (``agents/``): every algorithm trains on every action mode,
saved agents act as trained, a resumed run keeps its step count and replay buffer, evaluation
reuses the agent's env settings, bad input stops with one line (exit code 2).

Tiny budgets: the kinematic tier, 2 rows, 1 s episodes, 8-unit networks.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")


from heave_gym import evaluation as shared
from heave_gym.controllers import AnalyticController
from heave_gym.envs import ENV_IDS, load_scenario
from heave_gym.envs.task import ACTION_MODES
from heave_gym.metrics import episode_metrics, record_episode
from heave_gym.params import config_dir
from heave_gym.rl import evaluate as evaluation
from heave_gym.rl import hyperparameters as hp
from heave_gym.rl import train as training
from heave_gym.sb3 import ALGORITHMS, algorithm_class, load_model, make_vec_env

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "HeaveCrane-ScenarioA-v0"
OFF_POLICY = {"learning_starts": 16, "batch_size": 16, "buffer_size": 2000, "train_freq": 1,
              "gradient_steps": 1, "policy_kwargs": {"net_arch": [8, 8]}}  # fmt: skip
TINY: dict[str, dict[str, Any]] = {
    "ppo": {"n_steps": 32, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [8, 8]}},
    "sac": OFF_POLICY,
    "td3": OFF_POLICY,
    "tqc": {**OFF_POLICY, "policy_kwargs": {"net_arch": [8, 8], "n_quantiles": 5}},
}


@pytest.fixture(scope="module")
def short_scenario(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Scenario A lasting 1 s (50 steps), as a YAML file (a CLI can pass its path)."""
    path = tmp_path_factory.mktemp("scenario") / "A_short.yaml"
    data = load_scenario("A", overrides={"duration": 1.0}).model_dump(mode="json")
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _train(algo: str, out: Path, scenario: str, **kwargs: Any) -> training.TrainResult:
    options: dict[str, Any] = {
        "timesteps": 64,
        "seed": 0,
        "n_envs": 2,
        "env_kwargs": {"model": "kinematic", "scenario": scenario},
        "hyperparams": TINY[algo],
        "out": out,
        "eval_freq": 0,
        "eval_seeds": [500],
        "checkpoint_freq": 0,
        "progress_bar": False,
        "verbose": 0,
    }
    options.update(kwargs)
    return training.train(algo, ENV_ID, **options)


def _finite_metrics(summary: dict[str, dict[str, float]]) -> None:
    for name in ("rms_tool_point_error", "rms_pendulum_angle", "episode_return", "length"):
        assert math.isfinite(summary[name]["mean"]), name


@pytest.mark.parametrize("mode", ACTION_MODES)
@pytest.mark.parametrize("algo", ALGORITHMS)
def test_trains_saves_and_loads(algo: str, mode: str, tmp_path: Path, short_scenario: str) -> None:
    result = _train(algo, tmp_path / "run", short_scenario, env_kwargs={
        "model": "kinematic", "scenario": short_scenario, "action_mode": mode})  # fmt: skip
    model, metadata = result.model, result.metadata
    assert model.num_timesteps == 64
    assert metadata["status"] == "finished" and metadata["timesteps_done"] == 64
    assert metadata["algo"] == algo and metadata["env_kwargs"]["action_mode"] == mode
    for who in ("agent", "analytic"):
        _finite_metrics(metadata["final_evaluation"][who]["summary"])
    on_disk = json.loads((tmp_path / "run" / "metadata.json").read_text())
    assert on_disk["timesteps_done"] == 64 and on_disk["git_commit"] == metadata["git_commit"]
    # save -> load -> the same deterministic actions
    loaded, loaded_metadata = load_model(tmp_path / "run" / "model.zip")
    # a residual SAC trains as heave_gym.rl.residual.ResidualSAC (its critic burn-in) and
    # loads as the plain SAC it is for acting
    assert isinstance(model, type(loaded)) and loaded_metadata["algo"] == algo
    assert type(loaded) is type(model) or (algo, mode) == ("sac", "residual")
    obs = np.random.default_rng(0).uniform(-1, 1, (16, *model.observation_space.shape))
    obs = obs.astype(np.float32)
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )


@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_resume_keeps_step_count_and_replay_buffer(
    algo: str, tmp_path: Path, short_scenario: str
) -> None:
    out = tmp_path / "run"
    first = _train(algo, out, short_scenario, timesteps=128)
    assert first.model.num_timesteps == 128
    if algo == "sac":
        assert first.metadata["replay_buffer_transitions"] == 128
    resumed = training.train(
        None, None, out=out, resume=True, timesteps=256, progress_bar=False, verbose=0
    )
    model, metadata = resumed.model, resumed.metadata
    assert model.num_timesteps == 256 and metadata["timesteps_done"] == 256
    if algo == "sac":
        # 128 transitions kept from the first session, 128 added
        assert model.replay_buffer.size() * model.replay_buffer.n_envs == 256
        assert metadata["replay_buffer_transitions"] == 256
    else:
        assert model.get_vec_normalize_env() is not None  # the config normalises rewards
    assert [s["timesteps_from"] for s in metadata["sessions"]] == [0, 128]
    assert metadata["sessions"][1]["env_seed"] != 0  # new episodes, not a replay
    assert metadata["wall_time"] > first.metadata["wall_time"]
    assert metadata["command"] == first.metadata["command"]
    assert sorted(p.name for p in (out / "checkpoints").glob("*.zip")) == [
        "model_128_steps.zip",
        "model_256_steps.zip",
    ]
    assert len(list((out / "checkpoints").glob("model_replay_buffer_*"))) == (algo == "sac")
    assert len(list((out / "tb").iterdir())) == 1  # one TensorBoard run, continued
    with pytest.raises(shared.UsageError, match="differs from the run's"):
        training.train("td3", None, out=out, resume=True, timesteps=300, verbose=0)


def test_cpu_budget_counts_over_sessions(tmp_path: Path, short_scenario: str) -> None:
    """--cpu-budget stops a run once learning has used that much CPU time, and a resumed run
    continues the budget instead of starting a new one (docs/protocol.md §2)."""
    out = tmp_path / "run"
    first = _train("sac", out, short_scenario, timesteps=1_000_000, cpu_budget=0.5)
    spent = first.metadata["learning_cpu_time"]
    steps = first.metadata["timesteps_done"]
    assert first.metadata["status"] == "stopped_by_cpu_budget"
    assert 0 < steps < 1_000_000 and 0.5 <= spent < 1.5
    # the budget is spent: resuming with the same budget learns nothing more
    again = training.train(
        None, None, out=out, resume=True, cpu_budget=0.5, progress_bar=False, verbose=0
    )
    assert again.metadata["timesteps_done"] == steps
    assert again.metadata["status"] == "stopped_by_cpu_budget"
    assert again.metadata["learning_cpu_time"] == pytest.approx(spent)
    # a larger budget continues from what was spent
    more = training.train(
        None, None, out=out, resume=True, cpu_budget=1.0, progress_bar=False, verbose=0
    )
    assert more.metadata["timesteps_done"] > steps
    assert 1.0 <= more.metadata["learning_cpu_time"] < 2.0
    with pytest.raises(shared.UsageError, match="--cpu-budget -1"):
        _train("sac", tmp_path / "bad", short_scenario, cpu_budget=-1.0)


def test_a_residual_runs_best_model_is_never_worse_than_its_base(
    tmp_path: Path, short_scenario: str
) -> None:
    """The evaluation at 0 steps is the untrained residual agent, which is its base controller
    exactly (tests/test_residual.py): the best model kept (and shipped) can only beat it."""
    out = tmp_path / "residual"
    env_kwargs = {"model": "kinematic", "scenario": short_scenario, "action_mode": "residual"}
    hyperparams = {**OFF_POLICY, "actor_burn_in": 0}
    result = _train(
        "sac", out, short_scenario, timesteps=192, eval_freq=64, eval_seeds=[500, 501],
        env_kwargs=env_kwargs, hyperparams=hyperparams,
    )  # fmt: skip
    history = json.loads((out / "evaluations.json").read_text())
    assert [h["timesteps"] for h in history] == [0, 64, 128, 192]
    assert history[0]["agent"] == history[0]["analytic"]  # the zero residual: the base
    assert any(h["agent"] != h["analytic"] for h in history[1:])  # and then it learned
    best = result.metadata["best_evaluation"]
    assert best["agent"]["episode_return"] == max(h["agent"]["episode_return"] for h in history)
    assert best["agent"]["episode_return"] >= history[0]["analytic"]["episode_return"]
    # best_model.zip is the model of that record: evaluated again, the same return
    from heave_gym.evaluation.rollout import evaluate as evaluate_policy

    model, _ = load_model(out / "best_model.zip")
    again = [m.episode_return for m in evaluate_policy(model, ENV_ID, env_kwargs, [500, 501])]
    assert math.isclose(float(np.mean(again)), best["agent"]["episode_return"], rel_tol=1e-9)


def test_a_resumed_run_keeps_its_evaluation_and_checkpoint_spacing(
    tmp_path: Path, short_scenario: str
) -> None:
    """Not given, --eval-freq and --checkpoint-freq are the stored run's on resume (not the
    defaults, which would thin its learning curve); given, they apply."""
    out = tmp_path / "run"
    _train("ppo", out, short_scenario, timesteps=64, eval_freq=32, checkpoint_freq=32)
    common = {"out": out, "resume": True, "progress_bar": False, "verbose": 0}
    resumed = training.train(None, None, timesteps=128, **common)
    assert (resumed.metadata["eval_freq"], resumed.metadata["checkpoint_freq"]) == (32, 32)
    history = json.loads((out / "evaluations.json").read_text())
    assert [h["timesteps"] for h in history] == [0, 32, 64, 96, 128]
    again = training.train(None, None, timesteps=192, eval_freq=0, **common)
    assert again.metadata["eval_freq"] == 0 and again.metadata["checkpoint_freq"] == 32


def test_periodic_evaluation_logs_agent_and_baseline(tmp_path: Path, short_scenario: str) -> None:
    out = tmp_path / "run"
    result = _train("td3", out, short_scenario, timesteps=128, eval_freq=64, checkpoint_freq=64)
    history = json.loads((out / "evaluations.json").read_text())
    # the untrained model first (a candidate of the best model), then every 64 steps
    assert [h["timesteps"] for h in history] == [0, 64, 128]
    assert history[0]["analytic"] == history[2]["analytic"]  # deterministic on fixed seeds
    # the learning curve against wall time: seconds since the run started, growing
    assert 0.0 <= history[0]["wall_time"] < history[1]["wall_time"] < history[2]["wall_time"]
    assert history[2]["wall_time"] <= result.metadata["wall_time"] + 1.0
    # and against the budget's clock: CPU s of learning, growing, within the run's total
    assert history[0]["learning_cpu_time"] == 0.0
    assert 0.0 < history[1]["learning_cpu_time"] < history[2]["learning_cpu_time"]
    assert history[2]["learning_cpu_time"] <= result.metadata["learning_cpu_time"] + 1e-6
    assert (out / "best_model.zip").is_file() and (out / "model.zip").is_file()
    assert result.metadata["final_evaluation"]["timesteps"] == 128
    # the best model is the evaluation of highest mean return, its record beside it
    best = max(history, key=lambda h: h["agent"]["episode_return"])
    record = json.loads((out / "best_model.json").read_text())
    assert record["timesteps"] == best["timesteps"] == result.metadata["best_evaluation"][
        "timesteps"]  # fmt: skip
    assert record["agent"] == best["agent"]
    events = list((out / "tb").rglob("events.out.tfevents.*"))
    assert events, "no TensorBoard event file"
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = EventAccumulator(str(events[0].parent)).Reload().Tags()["scalars"]
    assert "eval/agent/rms_tool_point_error" in tags
    assert "eval/analytic/rms_tool_point_error" in tags


def test_batched_evaluation_equals_record_episode(short_scenario: str) -> None:
    """The evaluator's batch (row i seeded seeds[i]) gives the metrics that
    heave_gym.metrics.record_episode gives on single gym.make envs (what the benchmark runs)."""
    seeds = [500, 501, 502]
    kwargs = {"scenario": short_scenario}
    batched = shared.evaluate(shared.builtin_factory("analytic"), ENV_ID, kwargs, seeds)
    for seed, metrics in zip(seeds, batched, strict=True):
        env = gym.make(ENV_ID, **kwargs)
        single = episode_metrics(record_episode(env, AnalyticController(env), seed=seed))
        assert metrics == single, seed


def test_evaluate_reads_the_agents_env_kwargs(tmp_path: Path, short_scenario: str) -> None:
    out = tmp_path / "residual"
    _train("sac", out, short_scenario, env_kwargs={
        "model": "kinematic", "scenario": short_scenario, "action_mode": "residual"})  # fmt: skip
    document = evaluation.run_evaluation(
        str(out / "model.zip"), ["A", "C"], [500, 501], max_steps=20
    )
    assert document["env_kwargs"] == {"model": "kinematic", "action_mode": "residual"}
    for scenario in ("A", "C"):
        for label in (str(out / "model.zip"), "analytic"):
            entry = document["results"][scenario][label]
            _finite_metrics(entry["summary"])
            assert [e["seed"] for e in entry["episodes"]] == [500, 501]
            assert all(e["length"] == 20 for e in entry["episodes"])
    with pytest.raises(shared.UsageError, match="trained with action_mode='residual'"):
        evaluation.run_evaluation(str(out), ["A"], [500], {"action_mode": "toolpoint_velocity"})
    # the command: a run folder works as well as its model.zip, --out writes JSON
    target = tmp_path / "eval.json"
    code = evaluation.main([str(out), "--scenarios", "B", "--seeds", "500", "--max-steps", "5",
                            "--out", str(target)])  # fmt: skip
    assert code == 0
    written = json.loads(target.read_text())
    assert written["results"]["B"]["analytic"]["episodes"][0]["length"] == 5
    assert written["command"][:2] == ["heave-gym", "evaluate"]


def test_command_line_trains_and_records_the_command(tmp_path: Path, short_scenario: str) -> None:
    out = tmp_path / "cli"
    argv = ["--algo", "ppo", "--env", ENV_ID, "--timesteps", "64", "--n-envs", "2",
            "--env-kwargs", "model=kinematic", f"scenario={short_scenario}",
            "--hyperparams", "n_steps=32", "batch_size=32", "n_epochs=1",
            "policy_kwargs={net_arch: [8, 8]}", "learning_rate=3e-4",
            "--eval-seeds", "501", "--out", str(out),
            "--no-progress-bar", "--verbose", "0"]  # fmt: skip
    assert training.main(argv) == 0
    metadata = json.loads((out / "metadata.json").read_text())
    assert metadata["command"] == ["heave-gym", "train", *argv]
    assert metadata["hyperparameters"]["learning_rate"] == 3e-4  # "3e-4" read as a number
    assert metadata["hyperparameters"]["n_envs"] == 2  # the value in force
    assert metadata["eval_seeds"] == [501]
    assert set(metadata["versions"]) >= {"stable-baselines3", "torch", "gymnasium", "numpy"}
    assert training.main(argv) == 2  # the folder holds a run: no silent overwrite


def test_configs_are_plain_yaml_with_provenance() -> None:
    """Each config has a default block and one block per env id (and may have a ``residual``
    block), each after a comment; every key is an argument of its algorithm, and the default
    config builds the model."""
    for algo in ALGORITHMS:
        path = config_dir() / "agents" / f"{algo}.yaml"
        text = path.read_text()
        data = yaml.safe_load(text)
        assert set(data) - {"residual"} == {"default", *ENV_IDS.values()}, algo
        lines = text.splitlines()
        for k, line in enumerate(lines):
            if re.match(r"^[A-Za-z]", line):
                assert lines[k - 1].startswith("#"), f"{path.name}: no comment before {line!r}"
        assert "rl-baselines3-zoo" in text and "adapted" in text
        for env_id in ENV_IDS.values():
            hyperparameters = hp.load_hyperparameters(algo, env_id)
            assert not any(isinstance(v, str) and "(" in v for v in hyperparameters.values())
        venv = make_vec_env(ENV_ID, 2, monitor=False, model="kinematic")
        kwargs = hp.algorithm_kwargs(algo, hyperparameters, 2)
        model = algorithm_class(algo)(hyperparameters["policy"], venv, **kwargs)
        assert model.gamma == hyperparameters["gamma"]


def test_bad_hyperparameters_are_named(tmp_path: Path) -> None:
    with pytest.raises(shared.UsageError, match=r"unknown hyperparameter\(s\) \['n_stepz'\]"):
        hp.load_hyperparameters("ppo", ENV_ID, overrides={"n_stepz": 3})
    bad = tmp_path / "bad.yaml"
    bad.write_text("default: {}\nHeaveCrane-ScenarioZ-v0: {}\n")
    with pytest.raises(shared.UsageError, match="'HeaveCrane-ScenarioZ-v0'"):
        hp.load_hyperparameters("ppo", ENV_ID, config=bad)
    with pytest.raises(shared.UsageError, match="norm_obs"):
        hp.reward_normalization({"normalize": True})
    with pytest.raises(shared.UsageError, match="activation_fn = 'Swish'"):
        hp.algorithm_kwargs("ppo", {"policy_kwargs": {"activation_fn": "Swish"}}, 2)
    with pytest.raises(shared.UsageError, match="EVALUATION_SEEDS"):
        training.train("ppo", ENV_ID, seed=999, n_envs=4, out=tmp_path / "x", verbose=0)


@pytest.mark.parametrize(
    ("command", "needle"),
    [
        (["-m", "heave_gym.cli", "train", "--algo", "dqn", "--env", ENV_ID], "'dqn'"),
        (["-m", "heave_gym.cli", "train", "--algo", "ppo", "--env", "Nope-v0"], "'Nope-v0'"),
        (["agents/train.py", "--algo", "sac", "--env", "CartPole-v1"], "'CartPole-v1'"),
        (["-m", "heave_gym.cli", "evaluate", "none", "--scenarios", "Z"], "['Z']"),
    ],
)
def test_bad_input_exits_2_with_one_line(command: list[str], needle: str) -> None:
    result = subprocess.run(
        [sys.executable, *command], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], result.stderr


def _strings(value: Any) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for item in value.values() for s in _strings(item)]
    if isinstance(value, list):
        return [s for item in value for s in _strings(item)]
    return []


def test_metadata_names_the_config_by_hash_and_holds_no_machine_path(
    tmp_path: Path, short_scenario: str
) -> None:
    import hashlib

    out = tmp_path / "run"
    _train("sac", out, short_scenario)
    metadata = json.loads((out / "metadata.json").read_text())
    assert "cwd" not in metadata
    packaged = config_dir() / "agents" / "sac.yaml"
    assert metadata["config"] == {
        "name": "sac.yaml",
        "source": "packaged",
        "sha256": hashlib.sha256(packaged.read_bytes()).hexdigest(),
    }
    absolute = [s for s in _strings(metadata) if s.startswith("/") or str(tmp_path) in s]
    assert absolute == []  # the scenario file is stored by its content
    assert metadata["env_kwargs"]["scenario"]["__scenario__"]["duration"] == 1.0
    commit = metadata["git_commit"]
    assert commit == "not a git checkout" or re.fullmatch(r"[0-9a-f]{40}(-dirty)?", commit)
    if commit.endswith("-dirty"):
        assert re.fullmatch(r"[0-9a-f]{64}", metadata["git_diff_sha256"])
    # a resume needs no scenario file: the run carries it
    Path(short_scenario).rename(tmp_path / "moved.yaml")
    try:
        resumed = training.train(None, None, out=out, resume=True, timesteps=96, verbose=0,
                                 progress_bar=False)  # fmt: skip
    finally:
        (tmp_path / "moved.yaml").rename(short_scenario)
    assert resumed.model.num_timesteps == 96


def test_checkpoint_replay_buffer_holds_only_what_was_collected(
    tmp_path: Path, short_scenario: str
) -> None:
    out = tmp_path / "run"
    big = {**TINY["sac"], "buffer_size": 200_000}
    first = _train("sac", out, short_scenario, timesteps=128, hyperparams=big, checkpoint_freq=64)
    buffer = first.model.replay_buffer
    (saved,) = (out / "checkpoints").glob("model_replay_buffer_*_steps.pkl")
    arrays = [v for v in vars(buffer).values() if isinstance(v, np.ndarray) and v.ndim >= 1]
    capacity_bytes = sum(a.nbytes for a in arrays if len(a) == buffer.buffer_size)
    collected_bytes = capacity_bytes * buffer.pos / buffer.buffer_size
    size = saved.stat().st_size
    assert size < collected_bytes + 100_000, (size, collected_bytes)
    assert size < capacity_bytes / 50  # SB3's own pickle holds the whole capacity
    stored = buffer.observations[: buffer.pos].copy()
    resumed = training.train(None, None, out=out, resume=True, timesteps=192, verbose=0,
                             progress_bar=False)  # fmt: skip
    restored = resumed.model.replay_buffer
    assert restored.buffer_size == buffer.buffer_size  # the capacity is back
    assert restored.size() * restored.n_envs == 192
    np.testing.assert_array_equal(restored.observations[: len(stored)], stored)


def test_training_progress_in_a_log_and_bad_out(tmp_path: Path, short_scenario: str) -> None:
    out = tmp_path / "cli"
    argv = ["-m", "heave_gym.cli", "train", "--algo", "ppo", "--env", ENV_ID, "--timesteps", "64",
            "--n-envs", "2", "--env-kwargs", "model=kinematic", f"scenario={short_scenario}",
            "--hyperparams", "n_steps=32", "batch_size=32", "n_epochs=1",
            "--eval-freq", "0", "--eval-seeds", "501", "--verbose", "0"]  # fmt: skip
    result = subprocess.run([sys.executable, *argv, "--out", str(out)], capture_output=True,
                            text=True, timeout=300, check=False)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr  # a log gets lines, not redraws
    assert re.search(r"train: 64/64 steps \(100 %\) \[\d\d:\d\d<", result.stderr), result.stderr
    # --out on a file: one line before any work
    target = tmp_path / "a-file"
    target.write_text("x")
    result = subprocess.run([sys.executable, *argv, "--out", str(target / "run")],
                            capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "is a file" in lines[0] and str(target) in lines[0], lines
    result = subprocess.run([sys.executable, *argv, "--out", str(target)],
                            capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert result.returncode == 2 and "is a file" in result.stderr


class _Terminal(io.StringIO):
    """One terminal that stdout and stderr both write to, as in an interactive shell."""

    def isatty(self) -> bool:
        return True


def _screen(text: str) -> list[str]:
    """The lines a terminal shows for ``text``: a carriage return moves back to the start of
    the line, later characters overwrite earlier ones (escape sequences dropped)."""
    lines: list[list[str]] = [[]]
    column = 0
    for char in re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", text):
        if char == "\n":
            lines.append([])
            column = 0
        elif char == "\r":
            column = 0
        else:
            line = lines[-1]
            line.extend(" " * (column + 1 - len(line)))
            line[column] = char
            column += 1
    return ["".join(line).rstrip() for line in lines]


def test_sb3_tables_print_above_the_progress_bar(
    tmp_path: Path, short_scenario: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the bar on a terminal, SB3's log tables and the evaluation lines never print into
    the bar's line: each starts on a line of its own, and the bar ends on the last line."""
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stdout", terminal)
    monkeypatch.setattr(sys, "stderr", terminal)
    _train("ppo", tmp_path / "run", short_scenario, timesteps=128, eval_freq=64,
           progress_bar=True, verbose=1)  # fmt: skip
    monkeypatch.undo()
    screen = [line for line in _screen(terminal.getvalue()) if line]
    tables = [line for line in screen if line.startswith("| ") or set(line) == {"-"}]
    evaluations = [line for line in screen if line.startswith("eval at ")]
    assert len(tables) >= 8 and len(evaluations) == 3, screen  # 0, 64 and 128 steps
    bars = [i for i, line in enumerate(screen) if line.startswith("train:")]
    assert bars, screen
    for line in screen:  # the bar's line holds the bar alone, no table or evaluation
        if "train:" in line:
            assert re.fullmatch(r"train: +\d+%\|[^|]*\| \d+/128 \[[^\]]*\]", line), line
    # the bar was on the last line when training ended (the final summary follows it)
    assert bars[-1] >= max(i for i, line in enumerate(screen) if line.startswith(("| ", "eval")))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes everywhere; permissions cannot fail")
def test_train_out_not_writable(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    with pytest.raises(shared.UsageError, match="not writable"):
        training.train("ppo", ENV_ID, out=locked / "run", verbose=0)
    assert not (locked / "run").exists()


def test_a_model_that_does_not_fit_the_scenario_is_the_same_error_everywhere(
    tmp_path: Path, short_scenario: str
) -> None:
    from heave_gym import benchmark

    out = tmp_path / "valve"
    _train("ppo", out, short_scenario, env_kwargs={
        "model": "kinematic", "scenario": short_scenario, "action_mode": "valve"})  # fmt: skip
    (out / "metadata.json").unlink()  # no record of its action mode: the default is assumed
    model = str(out / "model.zip")
    with pytest.raises(shared.UsageError) as in_evaluate:
        evaluation.run_evaluation(model, ["A"], [500], {"model": "kinematic"})
    config = benchmark.BenchmarkConfig(("A",), (model,), (11,), "kinematic")
    with pytest.raises(shared.UsageError) as in_benchmark:
        benchmark.run.validate(config, tmp_path / "bench")
    for error in (in_evaluate.value, in_benchmark.value):
        assert str(error).startswith(f"policy {model!r}: its observation_space has shape (")
        assert "'env_id': 'HeaveCrane-ScenarioA-v0'" in str(error)
    assert str(in_evaluate.value) == str(in_benchmark.value)
    assert not (tmp_path / "bench" / "cells").exists()  # refused before any rollout


def _train_seeds(scenario: str, out: Path, *seeds_and_executor: str) -> Any:
    """``heave-gym train`` of a 64-step kinematic PPO in a subprocess, with the given
    ``--seeds`` (and executor) arguments, into ``out``."""
    argv = ["--algo", "ppo", "--env", ENV_ID, "--timesteps", "64", "--n-envs", "2",
            "--env-kwargs", "model=kinematic", f"scenario={scenario}",
            "--hyperparams", "n_steps=32", "batch_size=32", "n_epochs=1",
            "--eval-freq", "0", "--eval-seeds", "501", "--verbose", "0", "--no-progress-bar",
            *seeds_and_executor, "--out", str(out)]  # fmt: skip
    return subprocess.run([sys.executable, "-m", "heave_gym.cli", "train", *argv],
                          capture_output=True, text=True, timeout=600, check=False)  # fmt: skip


def test_seeds_train_as_ray_tasks(tmp_path: Path, short_scenario: str) -> None:
    """``--executor ray``: each seed a Ray task running its own single-threaded process, the
    runs the same as the local executor's (a local Ray cluster here)."""
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    result = _train_seeds(short_scenario, out, "--seeds", "0", "2", "--executor", "ray")
    assert result.returncode == 0, result.stderr
    assert "seeds [0, 2]: all finished" in result.stderr
    runs = {seed: json.loads((out / f"seed_{seed}" / "metadata.json").read_text())
            for seed in (0, 2)}  # fmt: skip
    assert [runs[s]["seed"] for s in (0, 2)] == [0, 2]
    assert all(run["status"] == "finished" and run["timesteps_done"] == 64 for run in runs.values())
    assert all(run["torch_threads"] == 1 for run in runs.values())
    assert "--executor" not in runs[0]["command"]  # each task runs one plain seed


def test_seeds_train_as_separate_single_threaded_processes(
    tmp_path: Path, short_scenario: str
) -> None:
    out = tmp_path / "seeds"
    result = _train_seeds(short_scenario, out, "--seeds", "1", "3", "--jobs", "2")
    assert result.returncode == 0, result.stderr
    runs = {seed: json.loads((out / f"seed_{seed}" / "metadata.json").read_text())
            for seed in (1, 3)}  # fmt: skip
    assert [runs[s]["seed"] for s in (1, 3)] == [1, 3]
    processes = {runs[s]["sessions"][0]["process"] for s in (1, 3)}
    assert len(processes) == 2 and os.getpid() not in processes
    assert all(run["torch_threads"] == 1 for run in runs.values())
    assert runs[1]["command"][-4:] == ["--seed", "1", "--out", str(out / "seed_1")]
    bad = _train_seeds(short_scenario, tmp_path / "bad", "--seeds", "2", "2")
    assert bad.returncode == 2 and "[2] given more than once" in bad.stderr
