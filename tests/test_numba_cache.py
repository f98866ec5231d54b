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
