"""Files and provenance of results: atomic writes, JSON without inf/NaN, versions, git state,
content hashes and the number format of the tables.

Shared by ``heave-gym benchmark``, ``heave-gym evaluate`` and ``heave-gym train`` (one
definition of each, docs/architecture.md §8).
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import subprocess
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "NOT_A_GIT_CHECKOUT",
    "file_sha256",
    "from_json",
    "git_commit",
    "git_state",
    "json_ready",
    "output_problem",
    "package_versions",
    "save_atomic",
    "sha256_bytes",
    "write_atomic",
]

NOT_A_GIT_CHECKOUT = "not a git checkout"
"""What :func:`git_commit` records for a package installed from a wheel."""
VERSIONED_PACKAGES = (
    "heave_gym",
    "gymnasium",
    "numpy",
    "numba",
    "scipy",
    "pydantic",
    "stable-baselines3",
    "sb3-contrib",
    "torch",
    "pyyaml",
)
"""Packages whose versions a result records (the ones installed)."""


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a reader sees the old file or the new, never half."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(handle, 0o666 & ~umask)  # mkstemp's 0600 would hide results from other users
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def output_problem(path: Path, folder: bool) -> str | None:
    """Why results cannot be written to ``path`` (a folder to fill, or a file), else None;
    the folder (the file's folder) is created. Checked before the work, so a bad path costs
    nothing. The probe file has a name of its own (``mkstemp``): two processes checking one
    folder never remove each other's."""
    path = Path(path)
    if not folder and path.is_dir():
        return "is a directory, expected a file path"
    directory = path if folder else path.parent
    existing = next(p for p in (directory, *directory.parents) if p.exists() or p == p.parent)
    if existing.exists() and not existing.is_dir():
        return f"not writable ({existing} is a file, not a folder)"
    try:
        directory.mkdir(parents=True, exist_ok=True)
        handle, probe = tempfile.mkstemp(dir=directory, prefix=".write-test.")
        os.close(handle)
        os.unlink(probe)
    except OSError as error:
        return f"not writable ({error.strerror or type(error).__name__})"
    return None


def save_atomic(save: Callable[[Path], None], path: Path) -> None:
    """``save(temporary)`` then rename onto ``path`` (for writers that take a path, such as
    SB3's ``model.save``): a reader sees the old file or the new."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.tmp")
    try:
        save(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def json_ready(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python values, paths as strings, and inf/NaN
    as the strings ``"inf"``, ``"-inf"``, ``"nan"`` (JSON has no such numbers;
    :func:`from_json` and ``float()`` read them back)."""
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, Mapping):
        return {str(key): json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, Path):
        return str(value)
    return value


def from_json(value: Any) -> Any:
    """A value written by :func:`json_ready`, with ``"inf"``/``"-inf"``/``"nan"`` as floats."""
    if isinstance(value, str) and value in ("inf", "-inf", "nan"):
        return float(value)
    return value


def package_versions() -> dict[str, str]:
    """Versions of Python and of the installed packages a result depends on."""
    from importlib.metadata import PackageNotFoundError, version

    import heave_gym

    out = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        if name == "heave_gym":  # the running code's own version, not an install's record
            out[name] = heave_gym.__version__
            continue
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            continue
    return out


def sha256_bytes(data: bytes) -> str:
    """Hex SHA-256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's content."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _git(folder: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(folder), *args],
        capture_output=True,
        text=True,
        check=True,
        timeout=20,
    ).stdout


def git_state() -> dict[str, Any]:
    """The git state of the checkout this package runs from.

    ``{"commit": ..., "dirty": bool, "diff_sha256": ...}`` where ``diff_sha256`` hashes
    ``git diff HEAD`` of tracked files (None when clean), or ``{"commit": "not a git
    checkout"}`` for an installed wheel (the package folder is not tracked by git).
    """
    import heave_gym

    package = Path(heave_gym.__file__).parent
    try:
        _git(package, "ls-files", "--error-unmatch", "__init__.py")  # tracked, not site-packages
        commit = _git(package, "rev-parse", "HEAD").strip()
        diff = _git(package, "diff", "HEAD", "--no-ext-diff", "--binary")
    except (OSError, subprocess.SubprocessError):
        return {"commit": NOT_A_GIT_CHECKOUT}
    dirty = bool(diff)
    return {
        "commit": commit,
        "dirty": dirty,
        "diff_sha256": sha256_bytes(diff.encode()) if dirty else None,
    }


def git_commit() -> str:
    """The checkout's commit (``-dirty`` with local changes), or ``"not a git checkout"``."""
    state = git_state()
    return str(state["commit"]) + ("-dirty" if state.get("dirty") else "")
