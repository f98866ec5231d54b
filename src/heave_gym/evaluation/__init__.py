"""The evaluation stack shared by ``heave-gym evaluate``, ``heave-gym train`` and ``heave-gym
benchmark``: policy loading, batched rollouts, statistics over seeds, and result files.

It sits above :mod:`heave_gym.metrics` and below :mod:`heave_gym.benchmark` and
:mod:`heave_gym.rl` in the layers (docs/architecture.md).
"""

from __future__ import annotations

from heave_gym.evaluation.policies import (
    BASELINE,
    BUILTIN_POLICIES,
    TRUST_FLAG,
    UNPICKLED_NOTE,
    UsageError,
    ZeroPolicy,
    agent_metadata,
    builtin_factory,
    check_model_fits,
    check_model_spaces,
    check_seeds,
    load_model_file,
    load_policy,
    model_path,
    needs_unpickling,
    pretrained_agents,
    pretrained_dir,
    shipped_agent,
)
from heave_gym.evaluation.records import (
    NOT_A_GIT_CHECKOUT,
    file_sha256,
    from_json,
    git_commit,
    git_state,
    json_ready,
    output_problem,
    package_versions,
    save_atomic,
    sha256_bytes,
    write_atomic,
)
from heave_gym.evaluation.rollout import evaluate, rollout
from heave_gym.evaluation.statistics import (
    METRICS,
    MetricInfo,
    Statistic,
    format_statistic,
    metric_info,
    statistic,
    summarize,
    summarize_metrics,
    summary_table,
)
from heave_gym.evaluation.trained_env import (
    Staleness,
    env_identity,
    jsonable_env_kwargs,
    restore_env_kwargs,
    retrain_command,
    staleness,
)

HELD_OUT_SEEDS = tuple(range(1000, 1020))
"""The protocol's 20 held-out evaluation seeds (docs/protocol.md §6): no training row and no
evaluation during training ever uses them."""
EVALUATION_SEEDS = HELD_OUT_SEEDS[:5]
"""Seeds ``heave-gym benchmark`` evaluates on by default (the first five held-out seeds, to
keep the main job's cost; the protocol's evaluation passes all of :data:`HELD_OUT_SEEDS`)."""
TRAIN_EVAL_SEEDS = (500, 501, 502, 503, 504)
"""Seeds of the evaluations during training and of ``heave-gym evaluate`` by default;
disjoint from :data:`EVALUATION_SEEDS`."""

__all__ = [
    "BASELINE",
    "BUILTIN_POLICIES",
    "EVALUATION_SEEDS",
    "HELD_OUT_SEEDS",
    "METRICS",
    "NOT_A_GIT_CHECKOUT",
    "TRAIN_EVAL_SEEDS",
    "TRUST_FLAG",
    "UNPICKLED_NOTE",
    "MetricInfo",
    "Staleness",
    "Statistic",
    "UsageError",
    "ZeroPolicy",
    "agent_metadata",
    "builtin_factory",
    "check_model_fits",
    "check_model_spaces",
    "check_seeds",
    "env_identity",
    "evaluate",
    "file_sha256",
    "format_statistic",
    "from_json",
    "git_commit",
    "git_state",
    "json_ready",
    "jsonable_env_kwargs",
    "load_model_file",
    "load_policy",
    "metric_info",
    "model_path",
    "needs_unpickling",
    "output_problem",
    "package_versions",
    "pretrained_agents",
    "pretrained_dir",
    "restore_env_kwargs",
    "retrain_command",
    "rollout",
    "save_atomic",
    "sha256_bytes",
    "shipped_agent",
    "staleness",
    "statistic",
    "summarize",
    "summarize_metrics",
    "summary_table",
    "write_atomic",
]
