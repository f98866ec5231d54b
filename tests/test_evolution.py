"""Structured policies and their CMA-ES training (heave_gym.controllers.structured,
heave_gym.rl.evolution; docs/training.md, "Structured policies by CMA-ES")."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from heave_gym.controllers.structured import (
    PolicyFileError,
    PolicyStructure,
    StructuredPolicy,
    load_structured_policy,
)
from heave_gym.rl import evolution
from heave_gym.rl.evolution import CMAState, evolve, training_seeds

# a short episode on the fast tier keeps a training run to seconds
TINY = {"model": "kinematic", "max_episode_steps": 10}


def _sphere_losses(candidates: np.ndarray, optimum: np.ndarray) -> np.ndarray:
    return ((candidates - optimum) ** 2).sum(axis=1)


def test_cma_state_minimises_a_quadratic_and_resumes_bit_for_bit() -> None:
    """CMA-ES finds the minimum of a shifted sphere in 6-D (f from 7.75 at the start to below
    1e-8), and a state saved as JSON mid-run continues with the same candidates, bit for bit."""
    optimum = np.arange(6, dtype=float) * 0.5 - 1.0
    cma = CMAState(np.zeros(6) + 1.0, 0.5, None, seed=3)
    start = float(_sphere_losses(cma.mean[None], optimum)[0])
    for _ in range(20):
        x = cma.ask()
        cma.tell(x, _sphere_losses(x, optimum))
    saved = json.loads(json.dumps(cma.as_data()))  # plain data: JSON round trip
    resumed = CMAState.from_data(saved)
    for _ in range(130):
        x, y = cma.ask(), resumed.ask()
        np.testing.assert_array_equal(x, y)
        cma.tell(x, _sphere_losses(x, optimum))
        resumed.tell(y, _sphere_losses(y, optimum))
    assert start == pytest.approx(7.75)
    assert float(_sphere_losses(cma.mean[None], optimum)[0]) < 1e-8
    np.testing.assert_array_equal(cma.mean, resumed.mean)


def _toy_structure() -> PolicyStructure:
    """Observation (a, b, previous_action_0), one action, a filtered at 2 Hz, Δt = 0.05 s."""
    return PolicyStructure(
        observation_names=("a", "b", "previous_action_0"),
        action_dim=1,
        control_period=0.05,
        signals=("a",),
        cutoffs_hz=(2.0,),
        feature_center=np.array([0.1, 0.0, 0.0, 0.1]),
        feature_scale=np.array([2.0, 1.0, 1.0, 0.5]),
    )


def test_linear_policy_reproduces_a_hand_computed_action() -> None:
    """Two steps of the module's equations, computed by hand: filter, standardisation,
    integral and direct part, and the clip to [-1, 1]."""
    structure = _toy_structure()
    w, b, wi, bi = [0.5, -0.2, 0.1, 0.3], 0.05, [1.0, 0.0, 0.0, -2.0], 0.4
    policy = StructuredPolicy(structure, [*w, b, *wi, bi])
    obs1, obs2 = [0.3, -0.4, 0.0], [0.7, 0.2, 0.5]
    dt, alpha = 0.05, math.exp(-2 * math.pi * 2.0 * 0.05)
    center, scale = [0.1, 0.0, 0.0, 0.1], [2.0, 1.0, 1.0, 0.5]

    def standardised(raw: list[float]) -> list[float]:
        return [(r - c) / s for r, c, s in zip(raw, center, scale, strict=True)]

    z1 = obs1[0]  # the filter starts at the first value
    f1 = standardised([*obs1, z1])
    v1 = dt * (sum(a * f for a, f in zip(wi, f1, strict=True)) + bi)
    a1 = sum(a * f for a, f in zip(w, f1, strict=True)) + b + v1
    z2 = alpha * z1 + (1 - alpha) * obs2[0]
    f2 = standardised([*obs2, z2])
    v2 = v1 + dt * (sum(a * f for a, f in zip(wi, f2, strict=True)) + bi)
    a2 = sum(a * f for a, f in zip(w, f2, strict=True)) + b + v2
    got1, _ = policy.predict(np.array(obs1), episode_start=np.array([True]))
    got2, _ = policy.predict(np.array(obs2), episode_start=np.array([False]))
    assert got1.dtype == np.float32 and got1.shape == (1,)
    np.testing.assert_allclose([got1[0], got2[0]], [a1, a2], rtol=1e-6)
    # a big bias saturates at the box; an episode start clears the integral and the filter
    loud = StructuredPolicy(structure, [*w, 5.0, *wi, bi])
    assert loud.predict(np.array(obs1))[0][0] == 1.0
    again, _ = policy.predict(np.array(obs1), episode_start=np.array([True]))
    assert again[0] == got1[0]


def test_zero_parameters_are_the_zero_action() -> None:
    structure = _toy_structure()
    policy = StructuredPolicy(structure, np.zeros(structure.n_parameters))
    obs = np.random.default_rng(0).normal(size=(4, 3))
    np.testing.assert_array_equal(policy.predict(obs)[0], np.zeros((4, 1), dtype=np.float32))


def _random_policy(seed: int = 0, hidden: int = 0) -> StructuredPolicy:
    names = (*(f"o{k}" for k in range(7)), "previous_action_0", "previous_action_1")
    structure = PolicyStructure.for_layout(names, 2, 0.02, ("o0", "o3"), (0.5, 3.0), hidden)
    rng = np.random.default_rng(seed)
    structure = structure.with_standardisation(
        rng.normal(size=structure.n_features), rng.uniform(0.5, 2.0, structure.n_features)
    )
    return StructuredPolicy(structure, rng.normal(0, 0.3, structure.n_parameters), {"algo": "x"})


def _actions(policy: StructuredPolicy, observations: np.ndarray) -> np.ndarray:
    starts = np.ones(observations.shape[1], dtype=bool)
    out = []
    for obs in observations:
        out.append(policy.predict(obs, episode_start=starts)[0])
        starts[:] = False
    return np.stack(out)


@pytest.mark.parametrize("hidden", [0, 3])
def test_saved_policy_reloads_to_bit_identical_actions(tmp_path: Path, hidden: int) -> None:
    """Save, reload, the same actions bit for bit along 40 steps of 3 rows; a row alone gets
    the actions it gets in the batch (linear and one-hidden-layer policies)."""
    policy = _random_policy(hidden=hidden)
    assert ("hidden_weights" in policy.as_data()["parameters"]) == bool(hidden)
    observations = np.random.default_rng(1).normal(size=(40, 3, 9))
    before = _actions(policy, observations)
    path = policy.save(tmp_path / "policy.json")
    loaded = load_structured_policy(path)
    assert loaded.metadata == {"algo": "x"}
    np.testing.assert_array_equal(_actions(loaded, observations), before)
    np.testing.assert_array_equal(_actions(loaded, observations[:, 1:2]), before[:, 1:2])
    assert np.abs(before).max() > 0.1  # the comparison is of actions that vary


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        (lambda d: d.pop("format"), "format", "expected 'heave_gym.structured_policy'"),
        (lambda d: d["structure"].pop("feature_scale"), "structure.feature_scale", "missing"),
        (lambda d: d["parameters"].update(weights=[[1.0]]), "parameters.weights", "shape"),
        (lambda d: d["structure"].update(signals=["nope"]), "structure.signals", "nope"),
        (lambda d: d["structure"].update(action_dim=0), "structure.action_dim", ">= 1"),
        (lambda d: d["parameters"]["bias"].__setitem__(0, "x"), "parameters.bias", "numbers"),
    ],
)
def test_loading_refuses_a_malformed_file_naming_the_field(
    tmp_path: Path, change: object, field: str, words: str
) -> None:
    path = _random_policy().save(tmp_path / "policy.json")
    data = json.loads(path.read_text())
    change(data)  # type: ignore[operator]
    path.write_text(json.dumps(data))
    with pytest.raises(PolicyFileError, match=f"field '{field}'") as error:
        load_structured_policy(path)
    assert words in str(error.value)


def test_training_seeds_avoid_the_protocol_seeds() -> None:
    seeds = [s for g in range(50) for s in training_seeds(0, g, 8)]
    assert min(seeds) >= evolution.SEED_LOW > 1019
    assert training_seeds(0, 3, 4) == training_seeds(0, 3, 4) != training_seeds(0, 4, 4)


def _state(out: Path) -> dict:
    data = json.loads((out / "state.json").read_text())
    return {key: data[key] for key in ("cma", "history", "env_steps", "structure", "start")}


def _curve(state: dict) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in ("cpu_time", "wall_time")}
            for row in state["history"]]  # fmt: skip


def test_resumed_run_continues_as_an_uninterrupted_one(tmp_path: Path) -> None:
    """Two generations, then --resume to three: the CMA state and the curve are those of three
    generations in one go; the saved policy is the mean and evaluates through load_policy."""
    common = dict(env_id="HeaveCrane-ScenarioA-v0", env_kwargs=TINY, popsize=4,
                  seeds_per_candidate=2, init_seeds=2, verbose=0)  # fmt: skip
    evolve(**common, generations=3, out=tmp_path / "once")
    evolve(**common, generations=2, out=tmp_path / "twice")
    result = evolve(**common, generations=3, out=tmp_path / "twice", resume=True)
    once, twice = _state(tmp_path / "once"), _state(tmp_path / "twice")
    assert once["cma"] == twice["cma"]
    assert _curve(once) == _curve(twice)
    assert once["env_steps"] == twice["env_steps"] == 2 * 10 + 3 * 5 * 2 * 10
    metadata = json.loads((tmp_path / "twice" / "metadata.json").read_text())
    assert metadata["algo"] == "cma-es" and metadata["generations"] == 3
    assert metadata["env_identity"]["env_config_sha256"]
    assert len(metadata["sessions"]) == 2
    np.testing.assert_array_equal(result.policy.parameters, np.array(twice["cma"]["xmean"]))

    from heave_gym.evaluation import load_policy

    policy, meta, _ = load_policy(str(tmp_path / "twice"))
    assert isinstance(policy, StructuredPolicy) and meta["env_kwargs"]["model"] == "kinematic"
    np.testing.assert_array_equal(policy.parameters, result.policy.parameters)


def test_cpu_budget_and_interrupt_stop_with_the_last_generation_saved(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    common = dict(env_id="HeaveCrane-ScenarioA-v0", env_kwargs=TINY, popsize=4,
                  seeds_per_candidate=1, init_seeds=1, verbose=0)  # fmt: skip
    spent = evolve(**common, cpu_budget=1e-6, out=tmp_path / "budget")
    assert spent.status == "stopped_by_cpu_budget" and spent.metadata["generations"] == 0

    calls = []
    original = evolution.population_returns

    def interrupted(*args: object, **kwargs: object) -> object:
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    monkeypatch.setattr(evolution, "population_returns", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evolve(**common, out=tmp_path / "stop")
    metadata = json.loads((tmp_path / "stop" / "metadata.json").read_text())
    assert metadata["status"] == "interrupted" and metadata["generations"] == 1
    assert load_structured_policy(tmp_path / "stop" / "policy.json").metadata["generations"] == 1


def test_bad_options_are_refused_before_any_rollout(tmp_path: Path) -> None:
    from heave_gym.evaluation import UsageError

    with pytest.raises(UsageError, match="--init 'sac'"):
        evolve(env_id="HeaveCrane-ScenarioA-v0", init="sac", out=tmp_path / "x")
    with pytest.raises(UsageError, match="--init lqr-kf with --hidden 4"):
        evolve(env_id="HeaveCrane-ScenarioA-v0", init="lqr-kf", hidden=4, out=tmp_path / "x")
    with pytest.raises(UsageError, match="--split: unknown split 'nope'"):
        evolve(env_id="HeaveCrane-ScenarioA-v0", split="nope", out=tmp_path / "x")
    with pytest.raises(UsageError, match=r"--signals/--cutoffs: signals \['nope'\]"):
        evolve(env_id="HeaveCrane-ScenarioA-v0", signals=["nope"], env_kwargs=TINY,
               out=tmp_path / "x")  # fmt: skip
