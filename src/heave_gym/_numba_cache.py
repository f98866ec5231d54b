"""Keep numba's on-disk caches consistent with the sources they were compiled from.

numba (``cache=True``) revalidates a cached function only against its own file, but our
kernels inline constants and functions from other modules (``layout.py``'s column indices, for
one). After an edit to such a module the cache of an unchanged file would silently keep the old
values. So on import we hash every compiled module's source together and, when the hash differs
from the one stored beside the caches, delete the package's cache files before numba reads them.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path
from typing import Any, TextIO

_PACKAGE = Path(__file__).resolve().parent
_COMPILED_DIRS = ("model", "control", "sim", "envs")
_MARKER = "heave_gym_sources.sha256"

COLD_COMPILE_TIME = "half a minute or more"
"""What a first compile of one env's kernels costs on a 2-core machine, as said to the user
(measured by ``benchmarks/cold_start.py``; the README quotes its figures)."""
ANNOUNCE_VARIABLE = "HEAVE_GYM_ANNOUNCE_COMPILE"
"""``1``: announce a first compile even when stderr is not a terminal; ``0``: never."""


def _sources_digest() -> str:
    """Hash of the modules that numba compiles (the ones holding ``@njit``)."""
    digest = hashlib.sha256()
    for folder in _COMPILED_DIRS:
        for path in sorted((_PACKAGE / folder).glob("*.py")):
            source = path.read_bytes()
            if b"@njit" not in source and path.name != "_jit.py":
                continue  # pure-Python modules cannot make a compiled cache stale
            digest.update(f"{folder}/{path.name}".encode())
            digest.update(source)
    return digest.hexdigest()


def purge_stale_caches() -> None:
    """Delete numba cache files compiled from other sources than the installed ones."""
    digest = _sources_digest()
    for folder in _COMPILED_DIRS:
        cache = _PACKAGE / folder / "__pycache__"
        marker = cache / _MARKER
        try:
            if marker.is_file() and marker.read_text().strip() == digest:
                continue
            cache.mkdir(exist_ok=True)
            for stale in (*cache.glob("*.nbi"), *cache.glob("*.nbc")):
                stale.unlink(missing_ok=True)
            marker.write_text(digest)
        except OSError:
            # a read-only install: numba then cannot write caches there either
            continue


def _should_announce(stream: TextIO) -> bool:
    setting = os.environ.get(ANNOUNCE_VARIABLE, "")
    if setting in ("0", "1"):
        return setting == "1"
    # a terminal only: a pipe (a test, a log) gets no extra line on stderr
    return bool(getattr(stream, "isatty", lambda: False)())


def announce_first_compile(stream: TextIO | None = None) -> None:
    """Print one line when this process first compiles one of heave_gym's kernels (numba
    found no cached copy): a fresh install compiles for a minute or more, and without a word
    the wait looks like a hang. Later processes load the kernels from numba's cache."""
    from numba.core import event

    class _FirstCompile(event.Listener):
        said = False

        def on_start(self, ev: Any) -> None:
            if self.said:
                return
            function = getattr(ev.data.get("dispatcher"), "py_func", None)
            if not str(getattr(function, "__module__", "")).startswith("heave_gym."):
                return
            out = stream if stream is not None else sys.stderr
            self.said = True
            if _should_announce(out):
                print(
                    "heave_gym: compiling the physics kernels once for this machine "
                    f"({COLD_COMPILE_TIME}; later runs load them from numba's cache)",
                    file=out,
                    flush=True,
                )

        def on_end(self, ev: Any) -> None:
            pass

    event.register("numba:compile", _FirstCompile())
