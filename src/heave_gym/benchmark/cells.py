"""The benchmark's shared definitions: what a run evaluates (:class:`BenchmarkConfig`), one
rollout (:class:`Cell`) and its file name, and a scenario's env id. The runner
(:mod:`heave_gym.benchmark.run`), the report, the figures and the video read them from here,
so the report and the figures depend on the data, never on the runner."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from heave_gym.benchmark.policies import SCENARIO_OF_ID, agent_env_kwargs, agent_scenario
from heave_gym.evaluation import BUILTIN_POLICIES, UsageError, model_path, pretrained_agents
from heave_gym.evaluation.splits import DEFAULT_SPLITS, split_env_kwargs

__all__ = [
    "DEFAULT_MODEL",
    "BenchmarkConfig",
    "BenchmarkError",
    "Cell",
    "env_id_of",
    "policy_stem",
]

DEFAULT_MODEL = "hydraulic"
"""The model tier a benchmark runs at unless told (``--model``)."""
PATH_HASH_CHARACTERS = 12
"""Hex digits of a model path's hash in its cells' names (48 bits)."""
PATH_STEM_CHARACTERS = 60
"""Longest readable part of a model path in its cells' names (a file name has 255 bytes)."""


class BenchmarkError(UsageError):
    """Bad benchmark input, reported as one line before any rollout."""


def _safe(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in text)


@functools.cache
def _path_stem(policy: str, cwd: str) -> str:
    path = Path(cwd, model_path(policy) or policy).resolve()  # a run folder: its model.zip
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:PATH_HASH_CHARACTERS]
    return f"{_safe(f'{path.parent.name}_{path.name}')[-PATH_STEM_CHARACTERS:]}+{digest}"


def policy_stem(policy: str) -> str:
    """A policy's part of a cell file's name: a built-in's or a shipped agent's name as it is;
    for a model path, the model file's folder and name (``x_model.zip``, at most
    :data:`PATH_STEM_CHARACTERS`), ``+`` and a short hash of its resolved path, so two model
    files never share a name (``k/x/model.zip`` and ``k/x_model.zip`` once both flattened to
    ``k_x_model.zip``) and two spellings of one file share it."""
    if policy in BUILTIN_POLICIES or policy in pretrained_agents():
        return policy
    return _path_stem(policy, os.getcwd())


@dataclass(frozen=True)
class Cell:
    """One rollout: a policy on a scenario with a seed, in a robustness split, at a model
    tier."""

    policy: str
    scenario: str
    seed: int
    split: str = DEFAULT_SPLITS[0]
    model: str = DEFAULT_MODEL
    trust_pickled: bool = False  # BenchmarkConfig.trust_pickled_agents, for the worker

    @property
    def key(self) -> str:
        """The cell file's name: ``policy__scenario__seed`` (the policy as
        :func:`policy_stem`), ``__split`` appended for a split other than nominal and
        ``__model`` for a tier other than hydraulic (so the nominal hydraulic cells of
        earlier runs keep their names, and the two tiers' cells share a folder)."""
        split = "" if self.split == DEFAULT_SPLITS[0] else f"__{self.split}"
        tier = "" if self.model == DEFAULT_MODEL else f"__{self.model}"
        return f"{policy_stem(self.policy)}__{self.scenario}__{self.seed}{split}{tier}"

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The env arguments the cell runs with: the policy's own with the split laid over
        them (:mod:`heave_gym.evaluation.splits`), at the cell's model tier."""
        own = split_env_kwargs([self.split], self.scenario, agent_env_kwargs(self.policy))
        return {**own[self.split], "model": self.model}

    @property
    def series_key(self) -> str:
        """The ``series/`` file's name: only the first split keeps series, so no split (the
        tier stays: each tier's plots draw its own series)."""
        return dataclasses.replace(self, split=DEFAULT_SPLITS[0]).key


@dataclass(frozen=True)
class BenchmarkConfig:
    """What a benchmark run evaluates."""

    scenarios: tuple[str, ...]
    policies: tuple[str, ...]
    seeds: tuple[int, ...]
    model: str = DEFAULT_MODEL
    splits: tuple[str, ...] = DEFAULT_SPLITS
    trust_pickled_agents: bool = False  # load a model only unpickling rebuilds (its code runs)

    def cells(self) -> list[Cell]:
        """Every (split, policy, scenario, seed); a trained agent runs only on its own
        scenario, every policy on every split."""
        return [
            Cell(policy, scenario, seed, split, self.model, self.trust_pickled_agents)
            for split in self.splits
            for scenario in self.scenarios
            for policy in self.policies_on(scenario)
            for seed in self.seeds
        ]

    @functools.cached_property
    def _trained_on(self) -> dict[str, str | None]:
        """Each policy's own scenario (None: it runs on every scenario), read once per config:
        each read scans the shipped agents and parses a metadata.json, and the cells, checks
        and report ask for it per split × scenario (about 9 000 reads, 13 s of a main job run
        under cProfile with 27 agents, before)."""
        return {policy: agent_scenario(policy) for policy in self.policies}

    def policies_on(self, scenario: str) -> list[str]:
        """The policies that run on ``scenario``."""
        return [p for p in self.policies if self._trained_on[p] in (None, scenario)]


def env_id_of(scenario: str) -> str:
    """The registered env id of a scenario name."""
    for env_id, name in SCENARIO_OF_ID.items():
        if name == scenario:
            return env_id
    raise BenchmarkError(f"unknown scenario {scenario!r}")
