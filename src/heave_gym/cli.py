"""The ``heave-gym`` command: ``heave-gym benchmark|train|evaluate|dataset|evolve|curves [...]``.

``benchmark`` is :mod:`heave_gym.benchmark`; ``train`` and ``evaluate`` are
:mod:`heave_gym.rl.train` and :mod:`heave_gym.rl.evaluate` (they need the ``rl`` extra);
``dataset`` is :mod:`heave_gym.rl.datasets` (the ``datasets`` extra); ``evolve`` is
:mod:`heave_gym.rl.evolution` (CMA-ES, the ``es`` extra); ``curves`` is
:mod:`heave_gym.benchmark.curves` (extras ``rl`` and ``plot``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

__all__ = ["main"]

COMMANDS = {
    "benchmark": "heave_gym.benchmark.cli",
    "train": "heave_gym.rl.train",
    "evaluate": "heave_gym.rl.evaluate",
    "dataset": "heave_gym.rl.datasets",
    "evolve": "heave_gym.rl.evolution",
    "curves": "heave_gym.benchmark.curves",
}
"""Each command and the module whose ``main(argv)`` runs it."""
EXTRA_OF = {"train": "rl", "evaluate": "rl", "dataset": "datasets", "evolve": "es", "curves": "rl"}
"""The extra a command's module needs beyond the core install."""
SUMMARIES = {
    "benchmark": "every policy × scenario × seed, rolled out and reported",
    "train": "train an SB3 agent (extra rl); bound it with --cpu-budget SECONDS",
    "evaluate": "evaluate an agent or a built-in next to the analytic baseline (extra rl)",
    "dataset": "write Minari datasets of analytic and lqr-kf demonstrations (extra datasets)",
    "evolve": "train a structured (linear) policy by CMA-ES on the batched env (extra es)",
    "curves": "learning curves of training runs against env steps and CPU time, with the "
    "references (extras rl, plot)",
}
"""One line per command for ``heave-gym --help``; each command's own ``--help`` lists its
options with their defaults."""


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch ``heave-gym <command> [options]``; returns the exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="heave-gym",
        description="heave_gym: offshore hydraulic crane benchmark",
        epilog="heave-gym COMMAND --help lists the command's options and their defaults.",
    )
    parser.add_argument(
        "command",
        choices=list(COMMANDS),
        help="what to run: "
        + "; ".join(f"{name}: {summary}" for name, summary in SUMMARIES.items()),
    )
    if not args or args[0] in ("-h", "--help"):
        parser.print_help()
        return 0 if args else 2
    command, rest = args[0], args[1:]
    if command not in COMMANDS:
        parser.parse_args(args)  # prints the usage error and exits 2
        return 2
    try:
        module = importlib.import_module(COMMANDS[command])
    except ImportError as error:
        if command not in EXTRA_OF:
            raise
        extra = EXTRA_OF[command]
        print(
            f'heave-gym {command}: needs the {extra} extra (pip install "heave_gym[{extra}]"): '
            f"{error}",
            file=sys.stderr,
        )
        return 2
    if command in EXTRA_OF:
        return int(module.main(rest, prog=f"heave-gym {command}"))
    return int(module.main(rest))


if __name__ == "__main__":
    raise SystemExit(main())
