"""What a policy name stands for: the zero action, the analytic controller, a shipped agent
or a saved model, loaded the same way for ``heave-gym evaluate`` and ``heave-gym benchmark``.

A saved model is an SB3 ``model.zip`` or a structured policy's ``policy.json``
(:mod:`heave_gym.controllers.structured`, written by ``heave-gym evolve``: plain JSON, read
without running anything from it), given as the file or as its run folder.

A built-in is returned as a *factory* (a callable taking the env it will act on, single
``gym.make`` env or vector env alike); a model as the loaded policy with its metadata.

A model is loaded without running code from its file (:mod:`heave_gym.safe_load`: the
weights and plain data only, never an unpickled entry); one that cannot be rebuilt that way is
refused with one line naming :data:`TRUST_FLAG`, which loads it the Stable-Baselines3 way
(unpickling its ``data``) and is said in the results (:data:`UNPICKLED_NOTE`). A shipped agent
is checked against the package's manifest first (:mod:`heave_gym.evaluation.manifest`).
Loading a model first pins MKL's code path
(:func:`~heave_gym.evaluation.inference.pin_mkl_code_path`), so its actions are the same on
every x86-64 machine (and the same in a batch, :func:`heave_gym.evaluation.rollout`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym.evaluation.inference import pin_mkl_code_path
from heave_gym.evaluation.manifest import (
    ManifestError,
    agent_folders,
    agent_model_file,
    check_agent,
)

__all__ = [
    "BASELINE",
    "BUILTIN_POLICIES",
    "TRUST_FLAG",
    "UNPICKLED_NOTE",
    "PickledAgentError",
    "PolicyFactory",
    "UsageError",
    "ZeroPolicy",
    "agent_metadata",
    "builtin_factory",
    "check_model_fits",
    "check_model_spaces",
    "check_seeds",
    "load_model_file",
    "load_policy",
    "model_path",
    "needs_unpickling",
    "pretrained_agents",
    "pretrained_dir",
    "shipped_agent",
]

BUILTIN_POLICIES = ("none", "analytic-nocomp", "analytic", "lqr-kf", "analytic-oracle")
"""The zero action, the paper's controller without and with compensation, the model-based
reference (full-state LQR with a Kalman filter, :class:`heave_gym.controllers.LQRKFController`),
all designed on the nominal (design) rig, and the paper's controller redesigned for each
episode's true plant (an oracle, :class:`heave_gym.controllers.OracleController`)."""
BASELINE = "analytic"
"""The policy every evaluation is compared with: the paper's controller with compensation."""
TRUST_FLAG = "--trust-pickled-agents"
"""The opt-in of ``heave-gym evaluate`` and ``heave-gym benchmark`` to load a model whose
policy only unpickling rebuilds (Stable-Baselines3's ``load``, which runs code from the file)."""
UNPICKLED_NOTE = (
    f"loaded by unpickling its model.zip ({TRUST_FLAG}): code from the file ran on this machine"
)
"""Said of such a model in the benchmark report and in ``heave-gym evaluate``'s results."""

PolicyFactory = Callable[[Any], Any]


class UsageError(ValueError):
    """Bad input to a training run, an evaluation or a benchmark, reported as one line (exit
    code 2) before any work."""


class PickledAgentError(UsageError):
    """A model whose policy only unpickling rebuilds, refused without :data:`TRUST_FLAG`."""


class ZeroPolicy:
    """The zero action (the crane holds its joints still through the inner loops), for one
    observation ``(n_obs,)`` or a batch ``(n, n_obs)``."""

    def __init__(self, action_dim: int) -> None:
        self.action_dim = int(action_dim)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        shape = (self.action_dim,) if obs.ndim == 1 else (obs.shape[0], self.action_dim)
        return np.zeros(shape, dtype=np.float32), state


def check_seeds(seeds: Sequence[int], flag: str = "--seeds") -> None:
    """Refuse no seeds, a seed that is not a non-negative integer, and repeated seeds (each
    seed is one sample of an interval; a repeat would count it twice).

    Raises
    ------
    UsageError
        Naming ``flag`` and the offending values.
    """
    if not seeds:
        raise UsageError(f"{flag}: expected at least one seed")
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise UsageError(f"{flag} {seed!r}: expected non-negative integers")
    repeated = sorted({s for s in seeds if list(seeds).count(s) > 1})
    if repeated:
        raise UsageError(
            f"{flag} {list(seeds)}: {repeated} given more than once; each seed is one sample "
            "of the interval, so a repeat would count it twice"
        )


def builtin_factory(name: str) -> PolicyFactory:
    """The factory of a built-in policy (``none``, ``analytic``, ``analytic-nocomp``): it
    takes the env (single or vector) the policy acts on.

    Raises
    ------
    UsageError
        For a name that is not a built-in.
    """
    if name == "none":
        return lambda env: ZeroPolicy(env.action_space.shape[-1])
    if name in ("analytic", "analytic-nocomp"):
        compensation = name == "analytic"

        def build(env: Any) -> Any:
            from heave_gym.controllers import AnalyticController

            return AnalyticController(env, compensation=compensation)

        return build
    if name == "lqr-kf":

        def build_reference(env: Any) -> Any:
            from heave_gym.controllers import LQRKFController

            return LQRKFController(env)

        return build_reference
    if name == "analytic-oracle":

        def build_oracle(env: Any) -> Any:
            from heave_gym.controllers import OracleController

            return OracleController(env)

        return build_oracle
    raise UsageError(f"policy {name!r}: expected one of {list(BUILTIN_POLICIES)}")


def pretrained_dir() -> Path | None:
    """The shipped agents' folder, package data ``heave_gym/pretrained/`` (found through
    :mod:`importlib.resources`, so a wheel and a checkout alike have it); None if the package
    is not installed as files (a zip import)."""
    folder = resources.files("heave_gym") / "pretrained"
    return folder if isinstance(folder, Path) else None


def pretrained_agents(directory: Path | None = None) -> dict[str, Path]:
    """Shipped agents by name, each with its model file: the folders of ``directory``
    (default :func:`pretrained_dir`) holding an SB3 ``model.zip`` or a structured policy's
    ``policy.json`` (:func:`~heave_gym.evaluation.manifest.agent_folders`, the one definition
    the manifest uses too)."""
    directory = directory if directory is not None else pretrained_dir()
    return {} if directory is None else agent_folders(directory)


def model_path(name: str) -> Path | None:
    """The model file ``name`` stands for (a shipped agent, a model file, or a run folder
    holding ``model.zip`` or a structured policy's ``policy.json``), or None for a built-in or
    a name that is none of these."""
    if name in BUILTIN_POLICIES:
        return None
    path: Path | None = pretrained_agents().get(name, Path(name))
    if path is not None and path.is_dir():
        path = agent_model_file(path)
    return path if path is not None and path.is_file() else None


def agent_metadata(name: str) -> dict[str, Any]:
    """The ``metadata.json`` beside the model ``name`` stands for; ``{}`` for a built-in, a
    model without one, or one that does not read as a JSON object."""
    path = model_path(name)
    if path is None:
        return {}
    try:
        data = json.loads((path.parent / "metadata.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def shipped_agent(path: Path) -> str | None:
    """The shipped agent's name if ``path`` is the model file of one (a folder of
    :func:`pretrained_dir`), else None."""
    directory = pretrained_dir()
    if directory is None:
        return None
    folder = Path(path).resolve().parent
    return folder.name if folder.parent == Path(directory).resolve() else None


def _refusal(name: str, reason: Any) -> PickledAgentError:
    return PickledAgentError(
        f"policy {name!r}: refused: {reason}; rebuilding it needs unpickling its model.zip, "
        f"which runs code from the file: pass {TRUST_FLAG} only if you trust its source"
    )


def load_model_file(
    path: Path, name: str, trust_pickled: bool = False
) -> tuple[Any, dict[str, Any]]:
    """The policy of the SB3 model at ``path`` and its sibling metadata (``{}`` if none).

    MKL's code path is pinned first (:func:`~heave_gym.evaluation.inference.
    pin_mkl_code_path`: building the model runs MKL). The policy is rebuilt from the file's
    weights and plain data (:func:`heave_gym.safe_load.load_agent`, nothing unpickled); with
    ``trust_pickled``, a model that cannot be rebuilt so is loaded by Stable-Baselines3's
    ``load`` instead (:func:`heave_gym.sb3.load_model`). A shipped agent is first checked
    against the package's manifest.

    Raises
    ------
    UsageError
        Without the rl extra, for a shipped agent that differs from the manifest, or for a
        file that does not load (naming the policy); :class:`PickledAgentError` for a model
        only unpickling rebuilds, without ``trust_pickled`` (naming :data:`TRUST_FLAG`).
    """
    shipped = shipped_agent(path)
    if shipped is not None:
        try:
            check_agent(Path(path).resolve().parent.parent, shipped)
        except ManifestError as error:
            raise UsageError(f"policy {name!r}: {error}") from None
    if Path(path).suffix == ".json":  # a structured policy: plain data, no extra needed
        return _load_structured(Path(path), name)
    try:
        from heave_gym.safe_load import AgentFileError, NeedsUnpicklingError, load_agent
        from heave_gym.sb3 import load_model, read_metadata
    except ImportError as error:
        raise UsageError(
            f'policy {name!r}: loading a model needs the rl extra (pip install "heave_gym[rl]")'
        ) from error
    pin_mkl_code_path()  # before the model's initialisation first runs MKL
    try:
        metadata = read_metadata(path)
        return load_agent(path, metadata), metadata
    except NeedsUnpicklingError as error:
        if not trust_pickled:
            raise _refusal(name, error) from None
    except (AgentFileError, ValueError) as error:
        raise UsageError(f"policy {name!r}: {str(path)!r} does not load ({error})") from None
    try:
        return load_model(path)  # the opt-in: SB3's load, which unpickles
    except Exception as error:  # SB3 raises many types for a foreign file
        raise UsageError(f"policy {name!r}: {str(path)!r} does not load ({error})") from None


def _load_structured(path: Path, name: str) -> tuple[Any, dict[str, Any]]:
    """A structured policy file and its metadata (the sibling ``metadata.json``, else the
    file's own)."""
    from heave_gym.controllers.structured import PolicyFileError, load_structured_policy

    try:
        policy = load_structured_policy(path)
    except PolicyFileError as error:
        raise UsageError(f"policy {name!r}: {error}") from None
    try:
        metadata = json.loads((path.parent / "metadata.json").read_text())
    except (OSError, ValueError):
        metadata = None
    return policy, metadata if isinstance(metadata, dict) else dict(policy.metadata)


def needs_unpickling(name: str) -> bool:
    """Whether the model ``name`` stands for loads only by unpickling (with
    :data:`TRUST_FLAG`); False for a built-in, a rebuildable model or one that does not
    load at all."""
    path = model_path(name)
    if path is None:
        return False
    try:
        load_model_file(path, name)
    except PickledAgentError:
        return True
    except UsageError:
        return False
    return False


def load_policy(name: str, trust_pickled: bool = False) -> tuple[Any, dict[str, Any], str]:
    """The policy ``name`` stands for: ``(model or factory, metadata, label)``.

    A built-in gives its factory, ``{}`` and its name; a shipped agent's name, a model file or
    a run folder gives the loaded policy (:func:`load_model_file`, ``trust_pickled`` passed
    on), its metadata and the agent's name or the model's path.

    Raises
    ------
    UsageError
        For a name that is none of these or a file that does not load.
    """
    if name in BUILTIN_POLICIES:
        return builtin_factory(name), {}, name
    path = model_path(name)
    if path is None:
        raise UsageError(
            f"policy {name!r}: not a model file, a run folder with model.zip or policy.json, a "
            "shipped agent "
            f"({sorted(pretrained_agents())}) or one of {list(BUILTIN_POLICIES)}"
        )
    model, metadata = load_model_file(path, name, trust_pickled)
    # a shipped agent by its name, not by where this machine installed it
    return model, metadata, name if name in pretrained_agents() else str(path)


def check_model_fits(model: Any, env_id: str, env_kwargs: Mapping[str, Any], name: str) -> None:
    """Refuse a model whose observation or action shape differs from the env ``env_id`` built
    with ``env_kwargs`` (see :func:`check_model_spaces`)."""
    import gymnasium as gym

    env = gym.make(env_id, **dict(env_kwargs))
    try:
        check_model_spaces(model, env, name, {"env_id": env_id, **dict(env_kwargs)})
    finally:
        env.close()


def check_model_spaces(model: Any, env: Any, name: str, where: Mapping[str, Any]) -> None:
    """Refuse a model whose observation or action shape differs from ``env``'s.

    ``where`` names the env in the message (e.g. ``{"scenario": "A", "action_mode": ...}``).

    Raises
    ------
    UsageError
        Naming the policy, the space, both shapes and the env settings.
    """
    for space in ("observation_space", "action_space"):
        want = tuple(getattr(env, space).shape)
        got = tuple(getattr(model, space).shape)
        if want != got:
            raise UsageError(
                f"policy {name!r}: its {space} has shape {got}, the env {dict(where)} has "
                f"{want}; evaluate it with the env arguments it was trained with (its "
                "metadata.json's env_kwargs)"
            )
