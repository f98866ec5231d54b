"""Robustness splits: named evaluation sets of ``configs/splits.yaml`` (docs/protocol.md §5).

A split is env arguments laid over a policy's own (an agent's training settings), with extra
arguments per scenario: ``nominal`` (the nominal rig), ``randomized`` (``randomize=True``,
:data:`heave_gym.envs.randomization.DEFAULT_RANDOMIZATION`) and ``ood`` (out of distribution:
a heavier payload, longer latencies and, on SeaState, Hs drawn from 0.4-0.6 m, which the
scenario scales into the platform's ±0.30 m stroke: a steeper sea, not a higher heave), and the
friction envelope's two ends ``friction-low`` and ``friction-high`` (docs/model.md §10.4).

A split changes the *plant*, never the controllers' design model: its ``plant`` values
(``{rig parameter path: value}``) become point ranges of the env's randomisation, so the task's
design rig (``task.rig``: the nominal rig or the policy's own ``params``) stays what every
model-based controller is built on, and only the simulated rig (``task.plants``) changes. The
``analytic-oracle`` policy is the paper's controller redesigned for that true plant.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import yaml

from heave_gym.envs.randomization import DEFAULT_RANDOMIZATION
from heave_gym.params import config_dir

__all__ = ["DEFAULT_SPLITS", "SPLITS_FILE", "Split", "load_splits", "split_env_kwargs"]

SPLITS_FILE = config_dir() / "splits.yaml"
DEFAULT_SPLITS = ("nominal",)
"""What ``heave-gym benchmark`` evaluates without ``--splits`` (keeps the main job's cost)."""


@dataclass(frozen=True)
class Split:
    """One evaluation set: ``env`` for every scenario, ``scenarios[name]`` on top for one."""

    name: str
    description: str
    env: Mapping[str, Any]
    scenarios: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    plant: Mapping[str, float] = field(default_factory=dict)

    def env_kwargs(self, scenario: str) -> dict[str, Any]:
        """The split's env arguments on ``scenario``: with ``plant`` values, the randomisation
        on and each value a point range (over ``DEFAULT_RANDOMIZATION`` when ``env`` randomises,
        alone otherwise)."""
        kwargs = _overlay(self.env, self.scenarios.get(scenario, {}))
        if self.plant:
            ranges = dict(DEFAULT_RANDOMIZATION) if kwargs.get("randomize") is True else {}
            ranges.update({path: [value, value] for path, value in self.plant.items()})
            kwargs["randomize"] = True
            kwargs["randomize_ranges"] = ranges
        return kwargs


def _overlay(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """``top`` over ``base``: a mapping in both merges key by key, anything else replaces
    (unlike ``params.merge_overrides``, keys absent from ``base`` are added: a policy's own
    env arguments name only what it changed)."""
    merged = copy.deepcopy(dict(base))
    for key, value in top.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = _overlay(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _split(name: str, data: Any, path: Path) -> Split:
    where = f"{path.name}: {name}"
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected a mapping with description and env, got {data!r}")
    unknown = set(data) - {"description", "env", "scenarios", "plant"}
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}; expected description, "
                         "env, scenarios, plant")  # fmt: skip
    env = data.get("env") or {}
    scenarios = data.get("scenarios") or {}
    plant = data.get("plant") or {}
    if not isinstance(env, Mapping) or not isinstance(scenarios, Mapping):
        raise ValueError(f"{where}: env and scenarios must be mappings")
    if not isinstance(plant, Mapping):
        raise ValueError(f"{where}: plant = {plant!r}: expected a mapping of rig parameter "
                         "paths to values (SI)")  # fmt: skip
    for key in ("params", "randomize_ranges"):
        if plant and key in env:
            raise ValueError(f"{where}: env.{key} with plant: a split changes the plant "
                             "through plant alone (the design rig stays the policy's)")  # fmt: skip
    for path, value in plant.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: plant[{path!r}] = {value!r}: expected a number (SI)")
    plant = {str(path): float(value) for path, value in plant.items()}
    return Split(name, str(data.get("description", "")), dict(env), dict(scenarios), plant)


@cache
def _load(path: Path) -> dict[str, Split]:
    with open(path, encoding="utf-8") as handle:
        data = yaml.safe_load(handle)
    if not isinstance(data, Mapping) or not data:
        raise ValueError(f"{path.name}: expected a mapping of split names")
    return {str(name): _split(str(name), entry, path) for name, entry in data.items()}


def load_splits(path: Path = SPLITS_FILE) -> dict[str, Split]:
    """Every split of ``path`` (default ``configs/splits.yaml``) by name."""
    return dict(_load(Path(path)))


def split_env_kwargs(
    names: Sequence[str], scenario: str, own: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    """Per split name, ``own`` (a policy's env arguments) with the split laid over it.

    Raises
    ------
    ValueError
        For a split name that ``configs/splits.yaml`` does not define.
    """
    splits = load_splits()
    out = {}
    for name in names:
        if name not in splits:
            raise ValueError(f"--splits: unknown split {name!r}; expected some of {list(splits)}")
        out[name] = _overlay(own, splits[name].env_kwargs(scenario))
    return out
