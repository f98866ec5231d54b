"""Evaluate a saved agent, the analytic controller or the zero action next to the analytic baseline.

``heave-gym evaluate POLICY`` (or ``python agents/evaluate.py POLICY``) rolls POLICY out on each
chosen scenario × seed, all seeds of a scenario in one batch of
:func:`heave_gym.sb3.make_vec_env` (row i seeded with seed i, which reproduces a single
``gym.make`` env reset with that seed step for step), computes the metrics of
:mod:`heave_gym.metrics`, and prints per scenario a table of their mean ± 95 % confidence
half-width over seeds for POLICY and for the analytic controller on the same env settings and
seeds. ``--out file.json`` writes every episode's metrics and the summaries.

POLICY is a model file (``runs/.../model.zip``) or run folder, a shipped agent's name
(package data ``heave_gym/pretrained/<name>``), ``analytic``, ``analytic-nocomp`` or
``none``. A saved agent is evaluated with the env arguments it was trained with
(``env_kwargs`` in the ``metadata.json`` beside the model, e.g. ``action_mode=residual``);
``--env-kwargs`` may change others (the model tier, sensor noise, randomisation) but not the
action mode, which fixes the meaning of the agent's actions and observations.

The default seeds are the training evaluation seeds (500–504), not the benchmark's
``EVALUATION_SEEDS``, which are kept for ``heave-gym benchmark``.

A saved agent trained on another plant or scenario than today's (or whose metadata records no
``env_identity``) is stale (:func:`heave_gym.evaluation.staleness`): the command warns once
on stderr, as the benchmark report does, and the results document's ``stale`` says why.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from heave_gym.evaluation import (
    BASELINE,
    TRAIN_EVAL_SEEDS,
    UNPICKLED_NOTE,
    UsageError,
    builtin_factory,
    check_model_fits,
    check_seeds,
    evaluate,
    git_commit,
    json_ready,
    load_policy,
    needs_unpickling,
    output_problem,
    package_versions,
    staleness,
    summarize_metrics,
    summary_table,
    write_atomic,
)
from heave_gym.evaluation.choices import policy_choices, scenario_choices
from heave_gym.rl.common import (
    OneLineParser,
    jsonable_env_kwargs,
    parse_key_values,
    restore_env_kwargs,
)

__all__ = ["build_parser", "env_kwargs_for", "main", "run_evaluation"]


def env_kwargs_for(
    metadata: Mapping[str, Any], overrides: Mapping[str, Any], name: str
) -> dict[str, Any]:
    """The env arguments to evaluate a saved agent with: those it was trained with
    (``metadata["env_kwargs"]``, without ``scenario``: the evaluation chooses it), then
    ``overrides``; the action mode may not change.

    Raises
    ------
    UsageError
        If ``overrides`` changes the agent's action mode or sets ``scenario``.
    """
    if "scenario" in overrides:
        raise UsageError(
            f"--env-kwargs scenario=...: choose scenarios with --scenarios ({scenario_choices()})"
        )
    trained = restore_env_kwargs(metadata.get("env_kwargs"))
    trained.pop("scenario", None)
    trained_mode = trained.get("action_mode", "toolpoint_velocity")
    if metadata and overrides.get("action_mode", trained_mode) != trained_mode:
        raise UsageError(
            f"--env-kwargs action_mode={overrides['action_mode']}: {name} was trained with "
            f"action_mode={trained_mode!r} (its metadata.json); its actions mean nothing in "
            "another mode"
        )
    return {**trained, **overrides}


def build_parser(prog: str = "heave-gym evaluate") -> argparse.ArgumentParser:
    """The options of ``heave-gym evaluate``; every list of choices comes from the registries
    (:mod:`heave_gym.evaluation.choices`), every help names its default."""
    parser = OneLineParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("policy", help=f"the policy to evaluate: {policy_choices()}")
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=None,
        metavar="SCENARIO",
        help=f"scenarios, of {scenario_choices()} (default: all)",
    )
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=int,
        default=list(TRAIN_EVAL_SEEDS),
        metavar="SEED",
        help="episode seeds (default: the training evaluation seeds, "
        f"{' '.join(str(seed) for seed in TRAIN_EVAL_SEEDS)})",
    )
    parser.add_argument(
        "--env-kwargs",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="env arguments over the agent's own, values read as YAML (e.g. model=kinematic "
        "sensor_noise=false; default: none, the agent's metadata.json alone)",
    )
    parser.add_argument(
        "--out",
        default=None,
        help="write the results as JSON to this file (checked before the work; default: "
        "print the tables only)",
    )
    parser.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help="cap each episode's steps (default: the scenario's full episode)",
    )
    parser.add_argument(
        "--stochastic",
        action="store_true",
        help="sample the agent's actions (default: the deterministic mean action)",
    )
    parser.add_argument(
        "--no-baseline",
        action="store_true",
        help=f"do not evaluate the {BASELINE} baseline (default: evaluate it beside POLICY)",
    )
    parser.add_argument(
        "--trust-pickled-agents",
        action="store_true",
        help="also load a model only unpickling rebuilds (runs code from its file; default: "
        "refused)",
    )
    return parser


def _checked(function: Any, env_id: str, kwargs: Mapping[str, Any], *args: Any) -> Any:
    """``function(*args)``, with the env's ``TypeError``/``ValueError`` as a one-line
    :class:`UsageError` naming the env id and its arguments."""
    try:
        return function(*args)
    except UsageError:
        raise
    except (TypeError, ValueError) as error:
        raise UsageError(f"{env_id} with env_kwargs {dict(kwargs)}: {error}") from None


def run_evaluation(
    policy_name: str,
    scenarios: Sequence[str] | None = None,
    seeds: Sequence[int] = TRAIN_EVAL_SEEDS,
    env_kwargs: Mapping[str, Any] | None = None,
    max_steps: int | None = None,
    deterministic: bool = True,
    baseline: bool = True,
    command: Sequence[str] | None = None,
    trust_pickled: bool = False,
) -> dict[str, Any]:
    """Evaluate ``policy_name`` (and the baseline) on ``scenarios`` × ``seeds``; the results
    document that ``--out`` writes (see the module docstring)."""
    from heave_gym.envs import ENV_IDS

    names = list(scenarios) if scenarios else list(ENV_IDS)
    unknown = [s for s in names if s not in ENV_IDS]
    if unknown:
        raise UsageError(f"--scenarios {unknown}: expected some of {list(ENV_IDS)}")
    check_seeds(seeds)
    if max_steps is not None and max_steps < 1:
        raise UsageError(f"--max-steps {max_steps}: expected a positive number of steps")
    policy, metadata, label = load_policy(policy_name, trust_pickled)
    try:
        overrides = restore_env_kwargs(env_kwargs)
    except (TypeError, ValueError) as error:
        raise UsageError(f"--env-kwargs {dict(env_kwargs or {})}: {error}") from None
    kwargs = env_kwargs_for(metadata, overrides, policy_name)
    stale = staleness(metadata) if hasattr(policy, "predict") else None  # a built-in is never stale
    if hasattr(policy, "predict"):
        for scenario in names:
            _checked(check_model_fits, ENV_IDS[scenario], kwargs, policy, ENV_IDS[scenario],
                     kwargs, policy_name)  # fmt: skip
    runners = {label: policy}
    if baseline and label != BASELINE:
        runners[BASELINE] = builtin_factory(BASELINE)
    results: dict[str, Any] = {}
    for scenario in names:
        env_id = ENV_IDS[scenario]
        results[scenario] = {}
        for which, runner in runners.items():
            metrics = _checked(evaluate, env_id, kwargs, runner, env_id, kwargs, seeds,
                               deterministic, max_steps)  # fmt: skip
            results[scenario][which] = {
                "summary": summarize_metrics(metrics),
                "episodes": [
                    {"seed": seed, **m.as_dict()} for seed, m in zip(seeds, metrics, strict=True)
                ],
            }
    return {
        "policy": label,
        "algo": metadata.get("algo"),
        "trained_env_id": metadata.get("env_id"),
        "stale": stale.note if stale is not None else None,
        "unpickled": UNPICKLED_NOTE if trust_pickled and needs_unpickling(policy_name) else None,
        "env_kwargs": jsonable_env_kwargs(kwargs),
        "scenarios": names,
        "seeds": list(seeds),
        "deterministic": deterministic,
        "max_steps": max_steps,
        "results": results,
        "command": list(command) if command is not None else None,
        "git_commit": git_commit(),
        "versions": package_versions(),
    }


def main(argv: Sequence[str] | None = None, prog: str = "heave-gym evaluate") -> int:
    """Entry point of ``heave-gym evaluate``; returns the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(args_list)
    out = None if args.out is None else Path(args.out)
    problem = "expected a file path" if args.out == "" else None  # Path("") is "."
    if out is not None and problem is None:
        problem = output_problem(out, folder=False)
    if problem is not None:
        print(f"{prog}: --out {args.out!r}: {problem}", file=sys.stderr)
        return 2
    try:
        env_kwargs = parse_key_values(args.env_kwargs, "--env-kwargs")
        document = run_evaluation(
            args.policy,
            args.scenarios,
            args.seeds,
            env_kwargs,
            args.max_steps,
            deterministic=not args.stochastic,
            baseline=not args.no_baseline,
            command=[*prog.split(), *args_list],
            trust_pickled=args.trust_pickled_agents,
        )
    except UsageError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted; nothing written", file=sys.stderr)
        return 130
    if document["stale"] is not None:
        print(f"{prog}: warning: {document['policy']}: {document['stale']}", file=sys.stderr)
    if document["unpickled"] is not None:
        print(f"{prog}: warning: {document['policy']}: {document['unpickled']}", file=sys.stderr)
    for scenario, by_policy in document["results"].items():
        print(
            f"\n## Scenario {scenario}: seeds {document['seeds']}, env_kwargs "
            f"{document['env_kwargs']}\n"
        )
        print(summary_table({label: entry["summary"] for label, entry in by_policy.items()}))
    if out is not None:
        try:
            write_atomic(out, json.dumps(json_ready(document), indent=1).encode())
        except OSError as error:  # changed since the check: the tables above are the results
            print(f"{prog}: --out {args.out!r}: not written ({error})", file=sys.stderr)
            return 1
        print(f"\nwrote {out}")
    return 0
