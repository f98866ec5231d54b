"""The ``heave-gym`` command: ``heave-gym benchmark [...]``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch ``heave-gym <command> [options]``; returns the exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="heave-gym", description="heave_gym: offshore hydraulic crane benchmark"
    )
    parser.add_argument("command", choices=("benchmark",), help="what to run")
    if not args or args[0] in ("-h", "--help"):
        parser.print_help()
        return 0 if args else 2
    command, rest = args[0], args[1:]
    if command == "benchmark":
        from heave_gym.benchmark import main as benchmark_main

        return benchmark_main(rest)
    parser.parse_args(args)  # prints the usage error and exits 2
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
