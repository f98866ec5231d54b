"""Stale agents: training records the identity of its env (the EnvConfig content hash and the
package version); an agent whose identity differs from today's env for its own env id and env
arguments, or that records none (the shipped agents), is reported as stale everywhere: the
report's policy line, a mark and footnote in its tables, never best, ``stale`` in results.json
and summary.csv, and one warning from ``heave-gym evaluate``.

A tiny model: the kinematic tier, 2 rows, episodes capped at 50 steps, 8-unit networks.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path
from typing import Any

import pytest
import yaml

pytest.importorskip("stable_baselines3")

import heave_gym
from heave_gym import benchmark
from heave_gym.benchmark import summary
from heave_gym.benchmark.policies import agent_staleness
from heave_gym.benchmark.report import STALE_MARK, policy_description, render_report, write_report
from heave_gym.benchmark.statistics import results_document
from heave_gym.envs import scenarios
from heave_gym.evaluation import (
    NOT_A_GIT_CHECKOUT,
    agent_metadata,
    env_identity,
    pretrained_agents,
    staleness,
)
from heave_gym.params import config_dir
from heave_gym.rl import evaluate as evaluation
from heave_gym.rl import train as training
from heave_gym.sb3 import make_vec_env

ENV_ID = "HeaveCrane-ScenarioA-v0"
TINY_PPO = {"n_steps": 32, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [8, 8]}}
STALE_LINE = "stale: trained on a different plant/scenario ("


TRAINED_RIG = {"pendulum": {"mass": 2.0}}
"""The rig overrides the agent is trained with (kg)."""
CHANGED_RIG = {"pendulum": {"mass": 2.5}}
"""The same file after the plant changed."""


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict[str, Any]]:
    """A PPO agent trained on scenario A with the rig overrides of a YAML file: (run folder,
    that file, the env arguments)."""
    tmp_path = tmp_path_factory.mktemp("stale")
    rig = tmp_path / "rig.yaml"
    rig.write_text(yaml.safe_dump(TRAINED_RIG))
    env_kwargs = {"model": "kinematic", "max_episode_steps": 50, "params": str(rig)}
    out = tmp_path / "run"
    training.train("ppo", ENV_ID, timesteps=64, seed=0, n_envs=2, env_kwargs=env_kwargs,
                   hyperparams=TINY_PPO, out=out, eval_freq=0, eval_seeds=[500],
                   checkpoint_freq=0, progress_bar=False, verbose=0)  # fmt: skip
    return out, rig, env_kwargs


@pytest.fixture
def changed_plant(trained) -> Any:
    """The agent's rig file edited after training; restored afterwards."""
    _, rig, _ = trained
    rig.write_text(yaml.safe_dump(CHANGED_RIG))
    yield rig
    rig.write_text(yaml.safe_dump(TRAINED_RIG))


def test_training_records_the_env_it_trained_on(trained) -> None:
    out, _, env_kwargs = trained
    metadata = json.loads((out / "metadata.json").read_text())
    env = make_vec_env(ENV_ID, 1, **env_kwargs)
    try:
        trained_on = env.config.content_hash()  # the training env's own configuration
    finally:
        env.close()
    assert metadata["env_identity"] == {
        "env_config_sha256": trained_on,
        "heave_gym": heave_gym.__version__,
    }
    assert metadata["sessions"][0]["env_identity"] == metadata["env_identity"]
    assert staleness(metadata) is None
    assert agent_staleness(str(out)) is None
    assert STALE_MARK not in policy_description(str(out))


def test_a_changed_rig_parameter_makes_the_agent_stale(trained, changed_plant) -> None:
    out, rig, _ = trained
    stale = agent_staleness(str(out))
    assert stale is not None
    assert "content hash differs" in stale.reason
    assert stale.note.startswith(STALE_LINE)
    assert "retrain with `heave-gym train --algo ppo --env HeaveCrane-ScenarioA-v0" in stale.note
    rig.write_text(yaml.safe_dump(TRAINED_RIG))  # back as trained: fresh again
    assert agent_staleness(str(out)) is None


def test_a_changed_scenario_makes_the_agent_stale(trained, tmp_path, monkeypatch) -> None:
    out, _, _ = trained
    configs = tmp_path / "configs"
    shutil.copytree(config_dir(), configs)
    scenario_file = configs / "scenarios" / "A.yaml"
    data = yaml.safe_load(scenario_file.read_text())
    data["initial"]["pendulum_angle"] = 0.5  # scenario A of a later release
    scenario_file.write_text(yaml.safe_dump(data))
    monkeypatch.setattr(scenarios, "config_dir", lambda: configs)
    stale = agent_staleness(str(out))
    assert stale is not None and "content hash differs" in stale.reason


def test_a_new_package_version_makes_the_agent_stale(trained, monkeypatch) -> None:
    out, _, _ = trained
    monkeypatch.setattr(heave_gym, "__version__", "99.0.0")
    stale = agent_staleness(str(out))
    assert stale is not None and "today 99.0.0" in stale.reason


def test_an_agent_without_identity_is_stale_and_says_how_to_retrain(trained, tmp_path) -> None:
    """An agent of an earlier round (its metadata records no env identity) is stale, and its
    note names the commit it was trained at and the command that retrains it."""
    out, _, _ = trained
    legacy = tmp_path / "legacy"
    shutil.copytree(out, legacy)
    metadata = json.loads((legacy / "metadata.json").read_text())
    del metadata["env_identity"]
    metadata["git_commit"] = "0123456789abcdef"
    (legacy / "metadata.json").write_text(json.dumps(metadata))
    stale = agent_staleness(str(legacy))
    assert stale is not None and "records no env_identity" in stale.reason
    line = policy_description(str(legacy))
    assert f"{STALE_MARK} {STALE_LINE}" in line
    assert "trained at commit 0123456789" in line
    residual = staleness({"algo": "sac", "env_id": "HeaveCrane-SeaState-v0", "seed": 0,
                          "env_kwargs": {"action_mode": "residual"}})  # fmt: skip
    assert residual is not None
    assert residual.command == ("heave-gym train --algo sac --env HeaveCrane-SeaState-v0 --seed 0 "
                                "--env-kwargs action_mode=residual")  # fmt: skip
    assert staleness({}) is not None  # a model without metadata.json


@pytest.mark.parametrize(
    ("name", "earlier"),
    [
        ("B", {"reference": {"timing": "minimum_jerk", "ramp_time": None}}),  # the earlier law
        ("C", {"initial": {"pendulum_angle": 0.0}}),  # the payload started at rest
        ("A", {"metrics": {"residual_from": 0.0}}),  # only how A is measured changed
    ],
)
def test_an_agent_trained_on_an_earlier_scenario_is_stale(name: str, earlier: dict) -> None:
    """An agent whose recorded identity is that of the scenario before issue 12's redesign
    (one changed field each) is stale on today's scenario, and fresh on its own."""
    env_id = f"HeaveCrane-Scenario{name}-v0"
    old = scenarios.load_scenario(name, overrides=earlier)
    metadata = {"env_id": env_id, "env_kwargs": {}, "git_commit": NOT_A_GIT_CHECKOUT,
                "env_identity": env_identity(env_id, {"scenario": old})}  # fmt: skip
    stale = staleness(metadata)
    assert stale is not None and "content hash differs" in stale.reason
    assert staleness({**metadata, "env_identity": env_identity(env_id)}) is None


def test_env_identity_refuses_an_unknown_env_id() -> None:
    with pytest.raises(ValueError, match="env_id = 'CartPole-v1': expected one of"):
        env_identity("CartPole-v1")


def _records(policies: tuple[str, ...], seeds: tuple[int, ...]) -> list[dict[str, Any]]:
    """Cells where the stale agent is clearly best on every metric, were it allowed to be."""
    quality = {"none": 3.0, "analytic": 2.0, "analytic-nocomp": 2.5}
    records = []
    for policy in policies:
        for k, seed in enumerate(seeds):
            level = quality.get(policy, 0.1)
            record: dict[str, Any] = {"policy": policy, "scenario": "A", "seed": seed,
                                      "model": "hydraulic"}  # fmt: skip
            for info in summary.METRICS:
                better = level if info.better == "min" else -level
                record[info.name] = better + 0.001 * k
            records.append(record)
    return records


def test_the_report_marks_a_stale_agent_and_never_calls_it_best(trained, tmp_path) -> None:
    out, rig, _ = trained
    agent = str(out)
    policies = ("none", "analytic-nocomp", "analytic", agent)
    seeds = (1, 2, 3)
    config = benchmark.BenchmarkConfig(("A",), policies, seeds)
    records = _records(policies, seeds)
    fresh_report = render_report(config, {"cells": records, "git_commit": NOT_A_GIT_CHECKOUT,
                                          "versions": {}, "command": None}, [])  # fmt: skip
    fresh_row = next(line for line in fresh_report.splitlines() if line.startswith(f"| {agent} |"))
    assert "**" in fresh_row  # fresh, it is the best of its columns

    rig.write_text(yaml.safe_dump(CHANGED_RIG))
    try:
        results = results_document(config, records, None)
        report = render_report(config, results, [])
        write_report(config, results, [], tmp_path)
    finally:
        rig.write_text(yaml.safe_dump(TRAINED_RIG))
    assert results["stale"] == {"none": False, "analytic-nocomp": False, "analytic": False,
                                agent: True}  # fmt: skip
    assert results["stale_notes"][agent].startswith(STALE_LINE)
    policy_line = next(line for line in report.splitlines() if line.startswith(f"- `{agent}`"))
    assert f"{STALE_MARK} {STALE_LINE}" in policy_line
    rows = [line for line in report.splitlines() if f"{agent} {STALE_MARK} |" in line]
    assert len(rows) == 2  # the summary's row and the scenario table's
    assert all("**" not in row for row in rows)
    assert report.count(f"{STALE_MARK} stale: trained on a different plant/scenario than") == 2
    table = list(csv.DictReader(io.StringIO((tmp_path / "summary.csv").read_text())))
    assert {row["stale"] for row in table if row["policy"] == agent} == {"True"}
    assert {row["stale"] for row in table if row["policy"] != agent} == {"False"}


def test_evaluate_warns_once_for_a_stale_agent(trained, capsys) -> None:
    out, rig, _ = trained
    command = [str(out), "--scenarios", "A", "--seeds", "500", "--max-steps", "3", "--no-baseline"]
    assert evaluation.main(command) == 0
    assert "stale" not in capsys.readouterr().err
    rig.write_text(yaml.safe_dump(CHANGED_RIG))
    try:
        assert evaluation.main(command) == 0
    finally:
        rig.write_text(yaml.safe_dump(TRAINED_RIG))
    err = capsys.readouterr().err
    assert err.count(STALE_LINE) == 1
    assert f"heave-gym evaluate: warning: {out / 'model.zip'}: {STALE_LINE}" in err


def test_the_video_never_shows_a_stale_agent_as_the_best(trained, changed_plant) -> None:
    from heave_gym.benchmark.video import contender

    out, rig, _ = trained
    agent = str(out)
    policies = ("none", "analytic-nocomp", "analytic", agent)
    records = _records(policies, (1, 2, 3))
    assert contender(records, "A", policies) == "analytic-nocomp"  # stale: not shown as best
    rig.write_text(yaml.safe_dump(TRAINED_RIG))
    assert contender(records, "A", policies) == agent  # fresh, it is the best agent


def test_a_run_resumed_on_a_changed_plant_records_no_identity(trained, changed_plant, tmp_path):
    out, _, _ = trained
    copy = tmp_path / "resumed"
    shutil.copytree(out, copy)
    training.train(None, None, out=copy, resume=True, timesteps=128, progress_bar=False,
                   verbose=0)  # fmt: skip
    metadata = json.loads((copy / "metadata.json").read_text())
    assert metadata["timesteps_done"] >= 128
    assert metadata["env_identity"] is None  # half on the old plant, half on the new one
    assert metadata["sessions"][-1]["env_identity"] == env_identity(
        ENV_ID, {"model": "kinematic", "max_episode_steps": 50, "params": str(changed_plant)}
    )
    assert agent_staleness(str(copy)) is not None


CHANGED_SINCE_TRAINING = (
    "HeaveCrane-ScenarioA-v0",
    "HeaveCrane-ScenarioB-v0",
    "HeaveCrane-ScenarioC-v0",
    "HeaveCrane-SeaState-v0",
)
"""Env ids whose configuration changed after the shipped set was trained (issue 28): the reward
gained the ``stillness`` bonus (paid on A; a zero-weight term elsewhere, but the reward weights
are part of every env's identity) and the ``payload`` term, and C's and SeaState's primary
metric became the RMS payload error (the scenario file is part of the identity). Their agents
are stale until retrained."""
TRAINED_BEFORE_THE_CHANGE = ("af2599a6eb", "630ee59019", "8ab62fc1db")
"""The commits the shipped agents of :data:`CHANGED_SINCE_TRAINING` were trained at; an agent
trained later (a retrained or a new family, the CMA-ES one) is current."""


def test_the_agents_trained_on_today_s_envs_are_current() -> None:
    """The protocol's set (``<algo>_<scenario>_s<seed>``, SB3 agents and structured policies
    alike) records the env identity it was trained on; on today's package it is not stale,
    but for the agents trained before their scenario changed (:data:`CHANGED_SINCE_TRAINING`,
    :data:`TRAINED_BEFORE_THE_CHANGE`), which are."""
    recorded = [name for name in pretrained_agents() if "env_identity" in agent_metadata(name)]
    assert recorded, "the package ships agents trained under the protocol"
    for name in recorded:
        metadata = agent_metadata(name)
        changed = metadata.get("env_id") in CHANGED_SINCE_TRAINING and str(
            metadata.get("git_commit")).startswith(TRAINED_BEFORE_THE_CHANGE)  # fmt: skip
        assert (agent_staleness(name) is not None) == changed, name
