"""Generate rl-baselines3-zoo hyperparameter files from ``configs/agents/<algo>.yaml``.

``python agents/make_zoo_configs.py`` writes ``configs/agents/zoo/<algo>.yml`` for PPO, SAC,
TD3 and TQC: one block per registered heave_gym env id, the ``default:`` block merged in (as
:func:`heave_gym.rl.hyperparameters.load_hyperparameters` does), in the format of
``rl_zoo3.train --conf-file``:

    python -m rl_zoo3.train --algo sac --env HeaveCrane-ScenarioC-v0 --gym-packages heave_gym \\
        --conf-file configs/agents/zoo/sac.yml

The files are plain YAML (mappings, numbers, strings; no Python code strings for the zoo to
``eval``). What the zoo cannot take as plain YAML is dropped and named in the file's header:
``policy_kwargs.activation_fn`` (the zoo passes a mapping to the algorithm as it is, and SB3
wants a ``torch.nn`` class, which only a code string could give). ``normalize`` is written
expanded (``norm_obs: false``, ``norm_reward: true``, ``gamma``), the VecNormalize arguments
``agents/train.py`` uses.

``--check`` writes nothing and exits 1 if a file differs from what would be generated (CI,
``tests/test_rl_zoo.py``). Needs the ``rl`` extra (the configs are validated against the
algorithms' constructors), not rl_zoo3.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from heave_gym.rl.common import OneLineParser, UsageError
from heave_gym.rl.hyperparameters import load_hyperparameters, reward_normalization

__all__ = ["ALGORITHMS", "COMMAND", "DEFAULT_OUT", "main", "render", "write_all", "zoo_block"]

ROOT = Path(__file__).resolve().parents[1]
ALGORITHMS = ("ppo", "sac", "td3", "tqc")
COMMAND = "python agents/make_zoo_configs.py"
DEFAULT_SOURCES = ROOT / "configs" / "agents"
DEFAULT_OUT = DEFAULT_SOURCES / "zoo"
DROPPED_POLICY_KWARGS = {
    "activation_fn": "rl_zoo3 passes a policy_kwargs mapping to SB3 as it is, and SB3 needs a "
    "torch.nn class, which only a Python code string could give; the zoo trains with SB3's "
    "default activation instead (Tanh for PPO's MlpPolicy) unless it is given on the command "
    "line (agents/README.md, rl-baselines3-zoo)",
}
"""``policy_kwargs`` keys left out of the zoo files, and why."""


def _relative(path: Path) -> str:
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def zoo_block(algo: str, env_id: str, source: Path) -> tuple[dict[str, Any], list[tuple[str, Any]]]:
    """The zoo's hyperparameters of ``algo`` for ``env_id`` from our config ``source``, and
    the ``(key, value)`` pairs dropped from it.

    Raises
    ------
    UsageError
        For a config ``agents/train.py`` refuses, or a ``normalize.gamma`` other than the
        algorithm's ``gamma`` (the zoo sets VecNormalize's gamma to the algorithm's).
    """
    merged = load_hyperparameters(algo, env_id, config=source)
    block: dict[str, Any] = {}
    dropped: list[tuple[str, Any]] = []
    for key, value in merged.items():
        if key == "normalize":
            kwargs = reward_normalization(merged)
            if kwargs is None:
                continue
            if "gamma" in merged and kwargs["gamma"] != float(merged["gamma"]):
                raise UsageError(
                    f"{_relative(source)} ({env_id}): normalize.gamma = {kwargs['gamma']} "
                    f"differs from gamma = {merged['gamma']}; rl_zoo3 always uses the latter"
                )
            value = {k: kwargs[k] for k in sorted(kwargs)}
        elif key == "policy_kwargs":
            value = dict(value or {})
            for name in sorted(set(value) & set(DROPPED_POLICY_KWARGS)):
                dropped.append((f"policy_kwargs.{name}", value.pop(name)))
            if not value:
                continue
        block[key] = value
    return {key: block[key] for key in sorted(block)}, dropped


def render(algo: str, sources: Path = DEFAULT_SOURCES) -> str:
    """The text of ``configs/agents/zoo/<algo>.yml`` generated from ``sources/<algo>.yaml``."""
    from heave_gym import ENV_IDS

    source = sources / f"{algo}.yaml"
    blocks: dict[str, dict[str, Any]] = {}
    dropped: dict[tuple[str, str], list[str]] = {}
    for env_id in ENV_IDS:
        blocks[env_id], lost = zoo_block(algo, env_id, source)
        for key, value in lost:
            dropped.setdefault((key, repr(value)), []).append(env_id)
    header = [
        f"# GENERATED from {_relative(source)} by `{COMMAND}`;",
        "# do not edit: edit that file and regenerate (tests/test_rl_zoo.py fails while this",
        "# file is out of date). rl-baselines3-zoo hyperparameters for heave_gym: one block per",
        "# env id, the default block merged in; plain YAML (no code strings). Train with",
        f"#   python -m rl_zoo3.train --algo {algo} --env HeaveCrane-ScenarioC-v0 \\",
        f"#       --gym-packages heave_gym --conf-file configs/agents/zoo/{algo}.yml",
    ]
    for (key, value), env_ids in sorted(dropped.items()):
        where = "every env id" if len(env_ids) == len(ENV_IDS) else ", ".join(env_ids)
        reason = DROPPED_POLICY_KWARGS[key.split(".", 1)[1]]
        text = f"Dropped {key}: {value} ({where}): {reason}."
        header.append(textwrap.fill(text, 100, initial_indent="# ", subsequent_indent="#   "))
    body = yaml.safe_dump(blocks, sort_keys=False, default_flow_style=None, width=100)
    if yaml.safe_load(body) != blocks:  # e.g. a float that would read back as a string
        raise UsageError(f"{algo}: the generated YAML does not read back as written")
    blank_between = body.replace("\nHeaveCrane-", "\n\nHeaveCrane-")
    return "\n".join(header) + "\n\n" + blank_between


def write_all(
    out: Path = DEFAULT_OUT,
    sources: Path = DEFAULT_SOURCES,
    algorithms: Sequence[str] = ALGORITHMS,
    check: bool = False,
) -> list[Path]:
    """Write ``out/<algo>.yml`` for each algorithm (with ``check``: write nothing); the files
    that were out of date (missing or different)."""
    stale = []
    for algo in algorithms:
        path = out / f"{algo}.yml"
        text = render(algo, sources)
        if not path.is_file() or path.read_text() != text:
            stale.append(path)
            if not check:
                out.mkdir(parents=True, exist_ok=True)
                path.write_text(text)
    return stale


def main(argv: Sequence[str] | None = None) -> int:
    parser: argparse.ArgumentParser = OneLineParser(
        prog=COMMAND, description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    parser.add_argument(
        "--sources", type=Path, default=DEFAULT_SOURCES, help="folder of <algo>.yaml configs"
    )
    parser.add_argument("--algos", nargs="+", choices=ALGORITHMS, default=list(ALGORITHMS))
    parser.add_argument(
        "--check", action="store_true", help="write nothing; exit 1 if a file is out of date"
    )
    args = parser.parse_args(argv)
    try:
        stale = write_all(args.out, args.sources, args.algos, check=args.check)
    except UsageError as error:
        print(f"{COMMAND}: {error}", file=sys.stderr)
        return 2
    for path in stale:
        print(f"{'out of date' if args.check else 'wrote'}: {_relative(path)}")
    if not stale:
        print("up to date")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
