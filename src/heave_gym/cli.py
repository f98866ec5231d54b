"""The ``heave-gym`` command: ``heave-gym benchmark|train|evaluate [...]``.

``train`` and ``evaluate`` run ``agents/train.py`` and ``agents/evaluate.py`` of the source
checkout this package is installed from (they need the ``rl`` extra).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

__all__ = ["main"]

COMMANDS = ("benchmark", "train", "evaluate")


def _agents_module(name: str) -> ModuleType:
    """``agents.<name>`` of the checkout (``agents/`` beside ``src/``), importable whatever the
    current directory.

    Raises
    ------
    ImportError
        If there is no ``agents/`` folder (an installed wheel carries none).
    """
    root = Path(__file__).resolve().parents[2]
    folder = root / "agents"
    if not (folder / f"{name}.py").is_file():
        raise ImportError(
            f"{folder / (name + '.py')} not found: `heave-gym {name}` runs the training "
            "scripts of a source checkout (pip install -e '.[rl]')"
        )
    package = sys.modules.get("agents")
    if package is None or Path(getattr(package, "__file__", "") or "").parent != folder:
        spec = importlib.util.spec_from_file_location(
            "agents", folder / "__init__.py", submodule_search_locations=[str(folder)]
        )
        assert spec is not None and spec.loader is not None
        package = importlib.util.module_from_spec(spec)
        sys.modules["agents"] = package
        spec.loader.exec_module(package)
    return importlib.import_module(f"agents.{name}")


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch ``heave-gym <command> [options]``; returns the exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="heave-gym", description="heave_gym: offshore hydraulic crane benchmark"
    )
    parser.add_argument("command", choices=COMMANDS, help="what to run")
    if not args or args[0] in ("-h", "--help"):
        parser.print_help()
        return 0 if args else 2
    command, rest = args[0], args[1:]
    if command == "benchmark":
        from heave_gym.benchmark import main as benchmark_main

        return benchmark_main(rest)
    if command == "train":
        try:
            module = _agents_module("train")
        except ImportError as error:
            print(f"heave-gym train: {error}", file=sys.stderr)
            return 2
        return int(module.main(rest, prog="heave-gym train"))
    if command == "evaluate":
        try:
            module = _agents_module("evaluate")
        except ImportError as error:
            print(f"heave-gym evaluate: {error}", file=sys.stderr)
            return 2
        return int(module.main(rest, prog="heave-gym evaluate"))
    parser.parse_args(args)  # prints the usage error and exits 2
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
