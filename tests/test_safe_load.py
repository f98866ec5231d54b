"""Evaluating someone else's agent never runs their code (issue 32): a model is rebuilt from
its weights (``torch.load(..., weights_only=True)``) and the plain data of its zip
(:mod:`heave_gym.safe_load`), never by unpickling; a model only unpickling rebuilds is refused
with one line naming ``--trust-pickled-agents``; a shipped agent is checked against the
package's manifest of SHA-256 first.

The crafted zips are copies of a shipped agent whose pickled ``data`` entry, when unpickled,
opens (creates) a marker file: SB3's ``load`` creates it (the control), ``heave-gym evaluate``
and ``heave-gym benchmark`` never do. Runs are short: the kinematic tier, one seed, few steps.
"""

from __future__ import annotations

import base64
import contextlib
import json
import pickle
import pickletools
import shutil
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")

import cloudpickle
from agents import train_pretrained
from sb3_contrib import TQC
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common import save_util
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy

import heave_gym
from heave_gym import benchmark, safe_load
from heave_gym.benchmark import cli as benchmark_cli
from heave_gym.benchmark.report import policy_description
from heave_gym.evaluation import (
    TRUST_FLAG,
    UNPICKLED_NOTE,
    UsageError,
    load_model_file,
    load_policy,
    pretrained_agents,
    pretrained_dir,
    staleness,
)
from heave_gym.evaluation import manifest as manifest_module
from heave_gym.evaluation import policies as policies_module
from heave_gym.rl import evaluate as evaluation
from heave_gym.sb3 import algorithm_class, make_vec_env, read_metadata

ENV_ID = "HeaveCrane-ScenarioA-v0"
SOURCE = "sac_A_s0"
"""The shipped agent the crafted zips are copies of."""
N_OBSERVATIONS = 300


class _CreatesFile:
    """Unpickled, it opens ``path`` for writing: the file appears (what any payload could
    do instead: run a shell, read keys...)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self) -> tuple[Any, tuple[str, str]]:
        return (open, (self.path, "w"))


class CustomPolicy(ActorCriticPolicy):
    """A policy class of the agent's author: only unpickling its class rebuilds it."""


def _observations(space: gym.spaces.Box, n: int = N_OBSERVATIONS) -> np.ndarray:
    """``n`` observations over the box (and beyond it: the policy sees what the env gives),
    the bounds themselves among them."""
    rng = np.random.default_rng(32)
    low, high = np.maximum(space.low, -10.0), np.minimum(space.high, 10.0)
    observations = rng.uniform(1.2 * low, 1.2 * high, size=(n, *space.shape))
    observations[0], observations[1] = low, high
    return observations.astype(space.dtype)


def _same_actions(reference: Any, loaded: Any, observations: np.ndarray) -> None:
    """Bit for bit: deterministic actions of a batch and of single observations."""
    want, _ = reference.predict(observations, deterministic=True)
    got, _ = loaded.predict(observations, deterministic=True)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert np.array_equal(got, want)
    for row in observations[:5]:
        single = [m.predict(row, deterministic=True)[0] for m in (loaded, reference)]
        assert np.array_equal(*single)


def _craft(target: Path, key: str, marker: Path, source: str = SOURCE) -> Path:
    """A copy of shipped agent ``source``'s model.zip whose ``data[key]`` is a pickle that
    creates ``marker`` when unpickled."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(pretrained_agents()[source]) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(entries["data"])
    payload = base64.b64encode(pickle.dumps(_CreatesFile(marker), protocol=5)).decode()
    data[key][":serialized:"] = payload
    entries["data"] = json.dumps(data, indent=4).encode()
    with zipfile.ZipFile(target, "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)
    return target


def _refuse_unpickling(patch: pytest.MonkeyPatch) -> None:
    """Make cloudpickle's loads and SB3's reading of ``data`` (``json_to_data``, which
    unpickles) fail the test (pickle itself stays: numba reads its caches with it)."""

    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("something was unpickled")

    for name in ("loads", "load"):
        patch.setattr(cloudpickle, name, refuse)
    patch.setattr(save_util, "json_to_data", refuse)


@pytest.fixture
def no_unpickling(monkeypatch: pytest.MonkeyPatch) -> None:
    """Nothing is unpickled in the test (:func:`_refuse_unpickling`)."""
    _refuse_unpickling(monkeypatch)


# --- the shipped agents: the safe path, bit for bit SB3's -----------------------------------
SB3_AGENTS = sorted(name for name, path in pretrained_agents().items() if path.suffix == ".zip")
"""The shipped SB3 agents (``model.zip``); the others are structured policies (``policy.json``)."""
STRUCTURED_AGENTS = sorted(set(pretrained_agents()) - set(SB3_AGENTS))


@pytest.mark.parametrize("name", SB3_AGENTS)
def test_every_shipped_agent_loads_safely_with_sb3s_actions(name: str, monkeypatch) -> None:
    path = pretrained_agents()[name]
    metadata = read_metadata(path)
    reference = algorithm_class(metadata["algo"]).load(str(path), device="cpu")
    sampled = [reference.predict(_observations(reference.observation_space),
                                 deterministic=False)[0] for _ in range(2)]  # fmt: skip
    with monkeypatch.context() as patch:  # the safe path unpickles nothing
        _refuse_unpickling(patch)
        policy, loaded_metadata, label = load_policy(name)
    assert isinstance(policy, BasePolicy) and not isinstance(policy, BaseAlgorithm)
    assert label == name and loaded_metadata == metadata
    assert policy.observation_space == reference.observation_space
    assert policy.action_space == reference.action_space
    observations = _observations(policy.observation_space)
    # the same seed and gSDE exploration matrix as SB3's load: sampled actions agree too
    assert all(np.array_equal(policy.predict(observations, deterministic=False)[0], want)
               for want in sampled)  # fmt: skip
    _same_actions(reference, policy, observations)


@pytest.mark.parametrize("name", STRUCTURED_AGENTS)
def test_every_shipped_structured_policy_reloads_bit_identically(name: str, monkeypatch) -> None:
    """No SB3 load for a structured policy: the registry's load (manifest checked, nothing
    unpickled) acts as the file read directly, on batches and episode restarts."""
    from heave_gym.controllers.structured import StructuredPolicy, load_structured_policy

    path = pretrained_agents()[name]
    direct = load_structured_policy(path)
    with monkeypatch.context() as patch:
        _refuse_unpickling(patch)
        policy, metadata, label = load_policy(name)
    assert isinstance(policy, StructuredPolicy) and label == name
    assert metadata == read_metadata(path) and metadata["algo"] == "cma-es"
    observations = _observations(policy.observation_space).reshape(30, 10, -1)
    for step, batch in enumerate(observations):  # 30 steps of 10 rows, restarted at step 15
        starts = np.full(len(batch), step in (0, 15))
        want, _ = direct.predict(batch, episode_start=starts)
        got, _ = policy.predict(batch, episode_start=starts)
        assert np.array_equal(got, want)


def test_the_shipped_agents_are_ppo_and_sac_with_residual_ones() -> None:
    """What the parametrised tests cover (the other algorithms: the next test): SB3's PPO and
    SAC, residual SAC, and structured residual policies by CMA-ES."""
    kinds = {(read_metadata(p)["algo"], read_metadata(p)["env_kwargs"].get("action_mode"))
             for p in pretrained_agents().values()}  # fmt: skip
    sb3 = {("ppo", None), ("sac", None), ("sac", "residual")}
    assert sb3 <= kinds <= {*sb3, ("cma-es", "residual")}
    assert all(read_metadata(pretrained_agents()[n])["algo"] == "cma-es"
               for n in STRUCTURED_AGENTS)  # fmt: skip


def _box_env(low: float, high: float) -> gym.Env:
    """A tiny env with a 3-dim observation and a 2-dim action in [low, high]."""

    class Box(gym.Env):
        observation_space = gym.spaces.Box(-2.0, 2.0, (3,), np.float32)
        action_space = gym.spaces.Box(np.float32(low), np.float32(high), (2,), np.float32)

        def reset(self, *, seed=None, options=None):  # type: ignore[no-untyped-def]
            super().reset(seed=seed)
            return np.zeros(3, np.float32), {}

        def step(self, action):  # type: ignore[no-untyped-def]
            return np.zeros(3, np.float32), 0.0, True, False, {}

    return Box()


ALGORITHM_CASES = {
    "ppo-defaults": (PPO, {}),  # Tanh, orthogonal init, no gSDE
    "ppo-gsde-squashed": (
        PPO,
        {
            "use_sde": True,
            "policy_kwargs": {
                "squash_output": True,
                "activation_fn": __import__("torch").nn.ELU,
                "net_arch": {"pi": [16, 8], "vf": [4]},
                "log_std_init": -1.0,
            },
        },
    ),
    "sac": (SAC, {"policy_kwargs": {"net_arch": [8, 8]}}),
    "sac-gsde": (SAC, {"use_sde": True, "policy_kwargs": {"net_arch": [8], "clip_mean": 1.5}}),
    "td3": (TD3, {"policy_kwargs": {"net_arch": [8, 8], "n_critics": 1}}),
    "tqc": (TQC, {"policy_kwargs": {"net_arch": [8, 8], "n_quantiles": 5}}),
}


@pytest.mark.parametrize("case", sorted(ALGORITHM_CASES))
@pytest.mark.parametrize("bounds", [(-1.0, 1.0), (-2.5, 0.75)])
def test_every_algorithm_rebuilds_bit_for_bit(case: str, bounds: tuple, tmp_path: Path,
                                              no_unpickling: None) -> None:  # fmt: skip
    """PPO, SAC, TD3 and TQC, with gSDE, squashing, other activations and architectures, and
    an action range other than [-1, 1] (SB3 clips or rescales to it): the same actions."""
    cls, kwargs = ALGORITHM_CASES[case]
    extra = {"buffer_size": 100} if cls is not PPO else {"n_steps": 16, "batch_size": 16}
    model = cls("MlpPolicy", _box_env(*bounds), seed=3, device="cpu", **kwargs, **extra)
    model.save(tmp_path / "model.zip")
    policy = safe_load.load_agent(tmp_path / "model.zip")
    assert type(policy) is type(model.policy)
    _same_actions(model, policy, _observations(model.observation_space))


def test_a_bound_not_written_out_exactly_is_refused(tmp_path: Path) -> None:
    """numpy prints 1/3 in float32 as 0.33333334 (its 8 digits): maybe rounded, so the
    rebuilt action range might not be the saved one; refused rather than guessed."""
    model = TD3("MlpPolicy", _box_env(-1.0, 1 / 3), buffer_size=100, device="cpu",
                policy_kwargs={"net_arch": [4]})  # fmt: skip
    model.save(tmp_path / "model.zip")
    with pytest.raises(UsageError, match=r"action_space's high is not written out exactly"):
        load_model_file(tmp_path / "model.zip", "third")


def test_an_activation_is_read_from_the_plain_item_and_checked_against_the_pickle() -> None:
    """PPO's policy kwargs hold a class, so SB3 pickles them; the loader reads the items SB3
    writes beside the pickle and checks the pickle names no class but known ones."""
    with zipfile.ZipFile(pretrained_agents()["ppo_A_s0"]) as archive:
        data = json.loads(archive.read("data"))
    entry = data["policy_kwargs"]
    assert ":serialized:" in entry
    spec = safe_load.agent_spec(data, "ppo")
    assert spec.kwargs["activation_fn"].__name__ == "ReLU"
    assert spec.kwargs["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}
    assert spec.kwargs["use_sde"] is True  # PPO's own argument, a plain value of data
    evil = {**entry, "activation_fn": "<class 'payload.Evil'>"}
    with pytest.raises(safe_load.NeedsUnpicklingError, match="activation_fn"):
        safe_load.agent_spec({**data, "policy_kwargs": evil})
    with pytest.raises(safe_load.AgentFileError, match="says algo 'sac'"):
        safe_load.agent_spec(data, "sac")


def test_the_opcode_reader_names_globals_and_refuses_calls(tmp_path: Path) -> None:
    plain = {"a": [1, 2.5, "x"], "b": __import__("torch").nn.Tanh, "c": (None, True)}
    entry = {":serialized:": base64.b64encode(cloudpickle.dumps(plain)).decode()}
    assert safe_load._globals_of(entry, "k") == [("torch.nn.modules.activation", "Tanh")]
    marker = tmp_path / "created"
    payload = pickle.dumps(_CreatesFile(marker), protocol=5)
    assert "REDUCE" in {op.name for op, _, _ in pickletools.genops(payload)}
    entry = {":serialized:": base64.b64encode(payload).decode()}
    with pytest.raises(safe_load.NeedsUnpicklingError, match=r"calls or builds objects \(REDUCE"):
        safe_load._globals_of(entry, "k")
    assert not marker.exists()


# --- crafted zips: never run, refused or evaluated from plain data --------------------------
@pytest.mark.parametrize("key", ["policy_class", "lr_schedule"])
def test_the_crafted_entries_do_run_code_when_sb3_loads_them(key: str, tmp_path: Path) -> None:
    """The control: SB3's own load unpickles the entry and the file appears."""
    marker = tmp_path / "created"
    crafted = _craft(tmp_path / "agent" / "model.zip", key, marker)
    with contextlib.suppress(Exception):  # a file as policy class fails, after the payload ran
        SAC.load(str(crafted), device="cpu")
    assert marker.exists()


def _evaluate(model: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, str]:
    argv = [str(model), "--scenarios", "A", "--seeds", "500", "--max-steps", "5",
            "--no-baseline", "--env-kwargs", "model=kinematic", *extra]  # fmt: skip
    code = evaluation.main(argv)
    return code, capsys.readouterr().err


def _benchmark(model: Path, out: Path, capsys: pytest.CaptureFixture[str],
               *extra: str) -> tuple[int, str]:  # fmt: skip
    code = benchmark_cli.main(["--scenarios", "A", "--policies", str(model), "--seeds", "1",
                               "--jobs", "1", "--model", "kinematic", "--out", str(out),
                               *extra])  # fmt: skip
    return code, capsys.readouterr().err


def test_a_crafted_policy_class_is_refused_by_evaluate_and_benchmark(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_unpickling: None
) -> None:
    """The payload is the policy class itself: nothing rebuilds it without unpickling, so
    both commands refuse it in one line naming the opt-in, and the file never appears."""
    marker = tmp_path / "created"
    crafted = _craft(tmp_path / "agent" / "model.zip", "policy_class", marker)
    code, err = _evaluate(crafted, capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"heave-gym evaluate: policy {str(crafted)!r}: refused: ")
    assert "calls or builds objects (REDUCE)" in err and TRUST_FLAG in err
    code, bench_err = _benchmark(crafted, tmp_path / "bench", capsys)
    assert code == 2 and len(bench_err.strip().splitlines()) == 1, bench_err
    assert bench_err.startswith(f"heave-gym benchmark: policy {str(crafted)!r}: refused: ")
    assert bench_err.split(": ", 1)[1] == err.split(": ", 1)[1]  # the same line
    assert not (tmp_path / "bench" / "cells").exists()  # refused before any rollout
    assert not marker.exists()
    print(err + bench_err, file=__import__("sys").__stdout__)  # the refusal lines, for -s


def test_a_crafted_schedule_is_never_read_and_the_agent_evaluates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_unpickling: None
) -> None:
    """The payload sits in an entry no prediction needs (the learning-rate schedule): the
    policy is rebuilt from plain data and evaluates as the untouched agent does."""
    marker = tmp_path / "created"
    crafted = _craft(tmp_path / "agent" / "model.zip", "lr_schedule", marker)
    original = tmp_path / "original" / "model.zip"
    original.parent.mkdir()
    shutil.copy(pretrained_agents()[SOURCE], original)
    code, err = _evaluate(crafted, capsys, "--out", str(tmp_path / "crafted.json"))
    assert code == 0, err
    assert _evaluate(original, capsys, "--out", str(tmp_path / "original.json"))[0] == 0
    crafted_run, original_run = (
        json.loads((tmp_path / f"{which}.json").read_text()) for which in ("crafted", "original")
    )
    assert (crafted_run["results"]["A"][str(crafted)]["episodes"]
            == original_run["results"]["A"][str(original)]["episodes"])  # fmt: skip
    assert crafted_run["unpickled"] is None
    code, err = _benchmark(crafted, tmp_path / "bench", capsys)
    assert code == 0, err
    cells = json.loads((tmp_path / "bench" / "results.json").read_text())["cells"]
    assert [c["policy"] for c in cells] == [str(crafted)]
    assert UNPICKLED_NOTE not in (tmp_path / "bench" / "report.md").read_text()
    assert not marker.exists()


# --- the opt-in ----------------------------------------------------------------------------
@pytest.fixture
def custom_agent(tmp_path: Path) -> Path:
    """An untrained PPO agent with a policy class of its author's (this module's)."""
    venv = make_vec_env(ENV_ID, 1, model="kinematic")
    model = PPO(CustomPolicy, venv, n_steps=16, batch_size=16, device="cpu",
                policy_kwargs={"net_arch": [8]})  # fmt: skip
    path = tmp_path / "custom" / "model.zip"
    path.parent.mkdir()
    model.save(path)
    return path


def test_a_custom_policy_needs_the_opt_in_which_says_so(
    custom_agent: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name = str(custom_agent)
    with pytest.raises(UsageError, match=f"test_safe_load.CustomPolicy is not an algorithm's "
                                         f"MlpPolicy.*pass {TRUST_FLAG} only if"):  # fmt: skip
        load_policy(name)
    model, _, _ = load_policy(name, trust_pickled=True)  # SB3's load
    assert isinstance(model, BaseAlgorithm) and isinstance(model.policy, CustomPolicy)
    assert policies_module.needs_unpickling(name)
    assert UNPICKLED_NOTE[1:] in policy_description(name)
    code, err = _evaluate(custom_agent, capsys, TRUST_FLAG, "--out", str(tmp_path / "e.json"))
    assert code == 0, err
    assert f"heave-gym evaluate: warning: {name}: {UNPICKLED_NOTE}" in err
    assert json.loads((tmp_path / "e.json").read_text())["unpickled"] == UNPICKLED_NOTE
    code, err = _benchmark(custom_agent, tmp_path / "bench", capsys, TRUST_FLAG)
    assert code == 0, err
    report = (tmp_path / "bench" / "report.md").read_text()
    assert f"- `{name}`: a saved Stable-Baselines3 model" in report
    assert UNPICKLED_NOTE[1:] in report
    code, err = _benchmark(custom_agent, tmp_path / "refused", capsys)
    assert code == 2 and TRUST_FLAG in err and len(err.strip().splitlines()) == 1


def test_the_opt_in_loads_a_rebuildable_agent_from_plain_data_still(no_unpickling) -> None:
    policy, _, _ = load_policy(SOURCE, trust_pickled=True)
    assert isinstance(policy, BasePolicy)
    assert not policies_module.needs_unpickling(SOURCE)


# --- the manifest --------------------------------------------------------------------------
def test_the_manifest_lists_every_shipped_agent_and_file() -> None:
    directory = pretrained_dir()
    assert directory is not None
    listed = json.loads((directory / manifest_module.MANIFEST_NAME).read_text())["sha256"]
    assert set(listed) == set(pretrained_agents())
    for name, path in pretrained_agents().items():
        algo = "cma" if path.name == "policy.json" else "sac"  # the kinds' files
        assert set(listed[name]) >= set(train_pretrained.shipped_files(algo)), name
        manifest_module.check_agent(directory, name)  # raises on a difference


@pytest.fixture
def shipped_copy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The package's shipped agents folder, as a copy (manifest and one agent) that the
    policy registry uses instead."""
    directory = tmp_path / "pretrained"
    directory.mkdir()
    source = pretrained_dir()
    assert source is not None
    shutil.copy(source / manifest_module.MANIFEST_NAME, directory)
    shutil.copytree(source / SOURCE, directory / SOURCE)
    monkeypatch.setattr(policies_module, "pretrained_dir", lambda: directory)
    return directory


def test_a_modified_shipped_agent_is_refused_with_one_line(
    shipped_copy: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert isinstance(load_policy(SOURCE)[0], BasePolicy)  # the untouched copy verifies
    metadata = shipped_copy / SOURCE / "metadata.json"
    metadata.write_bytes(metadata.read_bytes() + b" ")  # one byte more: still valid JSON
    expected = (f"policy {SOURCE!r}: shipped agent {SOURCE!r} differs from the package's "
                "manifest (changed ['metadata.json']); reinstall heave_gym")  # fmt: skip
    code = evaluation.main([SOURCE, "--scenarios", "A", "--seeds", "500", "--max-steps", "5",
                            "--env-kwargs", "model=kinematic"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"heave-gym evaluate: {expected}"), err
    assert len(err.strip().splitlines()) == 1
    code = benchmark_cli.main(["--scenarios", "A", "--policies", SOURCE, "--seeds", "1",
                               "--out", str(tmp_path / "bench"), "--jobs", "1"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"heave-gym benchmark: {expected}"), err
    # an agent the manifest does not list, a file added, a file removed
    shutil.copytree(shipped_copy / SOURCE, shipped_copy / "sac_extra")
    with pytest.raises(UsageError, match="'sac_extra' is not in the package's manifest"):
        load_policy("sac_extra")
    model = pretrained_agents(shipped_copy)[SOURCE]
    (model.parent / "vecnormalize.pkl").write_bytes(b"")
    with pytest.raises(UsageError, match=r"added \['vecnormalize.pkl'\]"):
        load_model_file(model, str(model))  # by its path too
    (model.parent / "evaluations.json").unlink()
    with pytest.raises(UsageError, match=r"missing \['evaluations.json'\]"):
        load_policy(SOURCE)


def test_the_manifest_does_not_depend_on_the_plant(monkeypatch: pytest.MonkeyPatch) -> None:
    """A change of the plant (here: the package version in the env identity) makes the
    shipped agents stale, never unverifiable."""
    monkeypatch.setattr(heave_gym, "__version__", "99.0.0")
    _, metadata, _ = load_policy(SOURCE)
    assert staleness(metadata) is not None


def test_write_manifest_round_trip(tmp_path: Path) -> None:
    source = pretrained_dir()
    assert source is not None
    shutil.copytree(source / SOURCE, tmp_path / SOURCE)
    manifest_module.write_manifest(tmp_path)
    manifest_module.check_agent(tmp_path, SOURCE)
    listed = json.loads((tmp_path / manifest_module.MANIFEST_NAME).read_text())["sha256"]
    shipped = json.loads((source / manifest_module.MANIFEST_NAME).read_text())["sha256"]
    assert listed == {SOURCE: shipped[SOURCE]}
    config = benchmark.BenchmarkConfig(("A",), (SOURCE,), (1,))
    assert not config.trust_pickled_agents and not config.cells()[0].trust_pickled
