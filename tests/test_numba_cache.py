"""Stale numba caches are purged when any compiled module's source changes."""

from __future__ import annotations

from pathlib import Path

import pytest

import heave_gym
from heave_gym import _numba_cache


def test_changed_source_purges_caches(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "pkg"
    for folder in ("model", "envs"):
        (package / folder / "__pycache__").mkdir(parents=True)
        (package / folder / "a.py").write_text("@njit\ndef f(): return 1\n")
        (package / folder / "plain.py").write_text("Y = 1\n")
    monkeypatch.setattr(_numba_cache, "_PACKAGE", package)
    _numba_cache.purge_stale_caches()
    cached = package / "model" / "__pycache__" / "a.f-1.py311.nbi"
    cached.write_text("index")
    _numba_cache.purge_stale_caches()
    assert cached.exists(), "unchanged sources must keep their caches"
    (package / "envs" / "plain.py").write_text("Y = 2\n")  # not compiled: caches stay
    _numba_cache.purge_stale_caches()
    assert cached.exists()
    (package / "envs" / "a.py").write_text("@njit\ndef f(): return 2\n")  # another kernel
    _numba_cache.purge_stale_caches()
    assert not cached.exists()


def test_installed_package_has_a_current_marker() -> None:
    root = Path(heave_gym.__file__).parent
    marker = root / "model" / "__pycache__" / _numba_cache._MARKER
    assert marker.read_text().strip() == _numba_cache._sources_digest()


def _fresh_kernel(module: str) -> object:
    """A new jitted function that claims to live in ``module`` (never cached: it compiles)."""
    from numba import njit

    def kernel(x: float) -> float:
        return 2.0 * x

    kernel.__module__ = module
    return njit(kernel)


def test_a_first_compile_is_announced_once(monkeypatch: pytest.MonkeyPatch) -> None:
    import io

    monkeypatch.setenv(_numba_cache.ANNOUNCE_VARIABLE, "1")
    out = io.StringIO()
    _numba_cache.announce_first_compile(out)
    _fresh_kernel("not_heave_gym.elsewhere")(1.0)  # another package's compile: no word
    assert out.getvalue() == ""
    assert _fresh_kernel("heave_gym.model.fake")(1.0) == 2.0
    assert _fresh_kernel("heave_gym.sim.fake")(2.0) == 4.0
    lines = out.getvalue().splitlines()
    assert len(lines) == 1, lines  # one line per process, however many kernels compile
    assert "compiling the physics kernels once for this machine" in lines[0]
    assert _numba_cache.COLD_COMPILE_TIME in lines[0]


def test_no_announcement_into_a_pipe_unless_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    import io

    monkeypatch.delenv(_numba_cache.ANNOUNCE_VARIABLE, raising=False)
    out = io.StringIO()  # not a terminal: a test's or a log's stderr
    _numba_cache.announce_first_compile(out)
    _fresh_kernel("heave_gym.model.fake_pipe")(1.0)
    assert out.getvalue() == ""
    monkeypatch.setenv(_numba_cache.ANNOUNCE_VARIABLE, "0")
    assert not _numba_cache._should_announce(out)
