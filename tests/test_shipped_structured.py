"""The shipped CMA-ES family (issue 31): ``agents/train_pretrained.py`` trains it with
``heave-gym evolve`` and ships its plain-data folder (``policy.json``, ``metadata.json``,
``progress.csv``), which the policy registry lists as an agent, the manifest covers, and
``heave-gym evaluate`` and the benchmark load to the actions of the file read directly.

The runs are tiny: the kinematic tier, 10-step episodes, 2 generations of 4 candidates on one
seed each (the protocol's run is :data:`~agents.train_pretrained.BUDGET_SECONDS` of CPU).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from agents import train_pretrained as script

pytest.importorskip("cma")

import heave_gym
from heave_gym.benchmark.policies import agent_env_kwargs, agent_staleness, make_policy
from heave_gym.benchmark.report import policy_description
from heave_gym.controllers.structured import StructuredPolicy, load_structured_policy
from heave_gym.evaluation import UsageError, load_policy, pretrained_agents
from heave_gym.evaluation import manifest as manifest_module
from heave_gym.evaluation import policies as policies_module
from heave_gym.evaluation.rollout import evaluate as rollout_evaluate
from heave_gym.rl.evaluate import run_evaluation

ENV_ID = "HeaveCrane-ScenarioA-v0"
TINY = {"model": "kinematic", "max_episode_steps": 10}
SMOKE = ["--generations", "2", "--popsize", "4", "--seeds-per-candidate", "1",
         "--init-seeds", "1"]  # fmt: skip
"""Appended to the family's command (later options win): a smoke run, not the protocol."""


def _job() -> script.Job:
    """The shipped family's job for seed 0, on the tiny env."""
    algo, scenario, kwargs = next(entry for entry in script.SHIPPED if entry[0] == script.CMA)
    return script.Job(algo, scenario, 0, {**kwargs, **TINY})


def _ship(tmp_path: Path, executor: str = "local") -> tuple[int, Path]:
    """``run_all`` of the tiny CMA-ES job into ``tmp_path``: failures, the pretrained folder."""
    job = _job()
    failed = script.run_all([job], 1, 3600.0, executor=executor, runs=tmp_path / "runs",
                            pretrained=tmp_path / "pretrained", extra=SMOKE)  # fmt: skip
    return failed, tmp_path / "pretrained"


@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The pretrained folder holding the tiny shipped CMA-ES agent (and its manifest)."""
    failed, folder = _ship(tmp_path_factory.mktemp("cma"))
    assert failed == 0
    return folder


@pytest.fixture
def registry(shipped: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The policy registry's shipped agents are those of ``shipped``."""
    monkeypatch.setattr(policies_module, "pretrained_dir", lambda: shipped)
    return shipped


def test_the_family_is_shipped_under_the_protocol_names_and_options(tmp_path: Path) -> None:
    names = [job.name for job in script.missing(tmp_path) if job.algo == script.CMA]
    assert names == [f"cma_residual_{scenario}_s{k}" for scenario in "AC" for k in range(3)]
    job = script.Job("cma", "A", 1, {"action_mode": "residual"})
    args = script.command(job, runs=tmp_path)
    assert args[1:4] == ["-m", "heave_gym.cli", "evolve"]
    assert args[args.index("--cpu-budget") + 1] == "480"
    for flag, value in (("--split", "randomized"), ("--init", "zero"), ("--sigma", "0.004"),
                        ("--seeds-per-candidate", "4"), ("--seed", "1"),
                        ("--env", ENV_ID)):  # fmt: skip
        assert args[args.index(flag) + 1] == value, flag
    assert "action_mode=residual" in args and "--resume" not in args
    assert not Path(args[args.index("--out") + 1]).is_absolute()
    (tmp_path / job.name).mkdir()
    (tmp_path / job.name / "state.json").write_text("{}")  # a run with state: resumed
    assert "--resume" in script.command(job, runs=tmp_path)


def test_a_shipped_run_is_an_agent_folder_the_manifest_covers(shipped: Path) -> None:
    name = _job().name
    folder = shipped / name
    assert sorted(p.name for p in folder.iterdir()) == sorted(script.STRUCTURED_FILES)
    assert pretrained_agents(shipped) == {name: folder / "policy.json"}
    manifest_module.check_agent(shipped, name)  # raises on a difference
    listed = json.loads((shipped / manifest_module.MANIFEST_NAME).read_text())["sha256"]
    assert set(listed) == {name} and set(listed[name]) == set(script.STRUCTURED_FILES)
    metadata = json.loads((folder / "metadata.json").read_text())
    assert metadata["algo"] == "cma-es" and metadata["status"] == "finished"
    assert metadata["generations"] == 2 and metadata["split"] == "randomized"
    assert metadata["env_kwargs"] == {"action_mode": "residual", **TINY, "randomize": True}
    assert metadata["command"][:2] == ["heave-gym", "evolve"]
    assert not Path(metadata["command"][metadata["command"].index("--out") + 1]).is_absolute()
    # the learning curve: one row per generation, its env steps those the metadata counts
    with (folder / "progress.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["cma/generation"]) for r in rows] == [0, 1]
    steps = [int(r["time/total_timesteps"]) for r in rows]
    # the start's episode (10 steps), then 4 candidates and the mean on 1 seed, 10 steps each
    assert steps == [10 + 5 * 10, 10 + 2 * 5 * 10] and steps[-1] == metadata["timesteps_done"]
    assert all(float(r["time/learning_cpu_time"]) <= float(r["time/wall_time"]) + 1.0
               for r in rows)  # fmt: skip


def _episode_actions(policies: list[Any], env_kwargs: dict[str, Any], seed: int) -> np.ndarray:
    """One episode driven by ``policies[0]``, every policy asked each step; the actions
    ``(steps, n_policies, action_dim)``."""
    env = gym.make(ENV_ID, **env_kwargs)
    try:
        observation, _ = env.reset(seed=seed)
        actions, start, done = [], True, False
        while not done:
            step = [p.predict(observation[None], episode_start=np.array([start]))[0][0]
                    for p in policies]  # fmt: skip
            actions.append(step)
            observation, _, terminated, truncated, _ = env.step(step[0])
            start, done = False, terminated or truncated
    finally:
        env.close()
    return np.array(actions)


def test_the_shipped_policy_evaluates_as_the_file_read_directly(registry: Path) -> None:
    """The registry's load (``heave-gym evaluate``) and the benchmark's policy resolution act
    bit for bit as :class:`StructuredPolicy` loaded from the file, and ``heave-gym evaluate``'s
    episodes are those of a rollout of the file's policy."""
    name = _job().name
    direct = load_structured_policy(registry / name / "policy.json")
    assert np.any(direct.parameters != 0.0)  # two generations moved the mean off zero
    loaded, metadata, label = load_policy(name)
    assert isinstance(loaded, StructuredPolicy) and label == name
    assert metadata == json.loads((registry / name / "metadata.json").read_text())
    kwargs = {**agent_env_kwargs(name), "randomize": False}
    env = gym.make(ENV_ID, **kwargs)
    try:
        benchmarked = make_policy(name, env)
    finally:
        env.close()
    actions = _episode_actions([direct, loaded, benchmarked], kwargs, seed=500)
    assert actions.shape[0] == TINY["max_episode_steps"] and np.any(actions[:, 0] != 0.0)
    np.testing.assert_array_equal(actions[:, 1], actions[:, 0])
    np.testing.assert_array_equal(actions[:, 2], actions[:, 0])
    document = run_evaluation(name, ["A"], seeds=[500, 501], baseline=False,
                              env_kwargs={"randomize": False})  # fmt: skip
    assert document["policy"] == name and document["stale"] is None
    episodes = document["results"]["A"][name]["episodes"]
    expected = rollout_evaluate(load_structured_policy(registry / name / "policy.json"), ENV_ID,
                                kwargs, [500, 501])  # fmt: skip
    assert [{k: v for k, v in e.items() if k != "seed"} for e in episodes] == [
        m.as_dict() for m in expected]  # fmt: skip


def test_staleness_and_the_report_carry_the_structured_agent(
    registry: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    name = _job().name
    assert agent_staleness(name) is None  # trained on today's env (its env_identity)
    text = policy_description(name)
    kind = "CMA-ES structured (linear, filtered) policy trained on `HeaveCrane-ScenarioA-v0`"
    assert f"{kind} in action mode `residual`" in text and "Stable-Baselines3" not in text
    monkeypatch.setattr(heave_gym, "__version__", "99.0.0")  # the plant changed, say
    stale = agent_staleness(name)
    assert stale is not None and "trained with heave_gym" in stale.reason
    assert stale.command.startswith(f"heave-gym evolve --env {ENV_ID} --split randomized "
                                    "--init zero --sigma 0.004 --seeds-per-candidate 1 "
                                    "--cpu-budget 3600 --seed 0 --env-kwargs")  # fmt: skip


def test_a_modified_shipped_policy_is_refused(registry: Path) -> None:
    name = _job().name
    policy = registry / name / "policy.json"
    original = policy.read_bytes()
    try:
        policy.write_bytes(original + b" ")  # still valid JSON, one byte more
        with pytest.raises(UsageError, match=r"differs from the package's manifest "
                           r"\(changed \['policy.json'\]\)"):  # fmt: skip
            load_policy(name)
    finally:
        policy.write_bytes(original)
    assert isinstance(load_policy(name)[0], StructuredPolicy)


def test_the_family_trains_on_ray_as_locally(shipped: Path, tmp_path: Path) -> None:
    """``--executor ray``: the CMA-ES run as a Ray task, shipped with the same policy."""
    pytest.importorskip("ray", reason="Ray is not installed (extra distributed)")
    failed, remote = _ship(tmp_path, "ray")
    assert failed == 0
    name = _job().name
    local_policy = load_structured_policy(shipped / name / "policy.json")
    remote_policy = load_structured_policy(remote / name / "policy.json")
    np.testing.assert_array_equal(remote_policy.parameters, local_policy.parameters)
    manifest_module.check_agent(remote, name)
