"""Exact comparison of what envs return (tests/test_step_path.py, tests/test_env_conformance.py)."""

from __future__ import annotations

from typing import Any

import numpy as np


def assert_identical(actual: Any, desired: Any, where: str, rtol: float = 0.0) -> None:
    """Equal values of equal types, arrays bit for bit (dtype and shape too), dicts with the
    same keys in the same order. With ``rtol`` > 0, floats and float arrays agree to that
    relative tolerance instead (atol 1e-15 near zero); everything else stays exact."""
    assert type(actual) is type(desired), f"{where}: {type(actual)} != {type(desired)}"
    if isinstance(desired, dict):
        assert list(actual) == list(desired), f"{where}: keys {list(actual)} != {list(desired)}"
        for key in desired:
            assert_identical(actual[key], desired[key], f"{where}[{key!r}]", rtol)
    elif isinstance(desired, (list, tuple)):
        assert len(actual) == len(desired), where
        for k, (a, d) in enumerate(zip(actual, desired, strict=True)):
            assert_identical(a, d, f"{where}[{k}]", rtol)
    elif isinstance(desired, np.ndarray):
        assert actual.dtype == desired.dtype and actual.shape == desired.shape, where
        if rtol > 0.0 and desired.dtype.kind == "f":
            np.testing.assert_allclose(actual, desired, rtol=rtol, atol=1e-15, err_msg=where)
        else:
            np.testing.assert_array_equal(actual, desired, err_msg=where, strict=True)
    elif isinstance(desired, float) and np.isnan(desired):
        assert np.isnan(actual), where
    elif isinstance(desired, float) and rtol > 0.0:
        assert abs(actual - desired) <= rtol * abs(desired) + 1e-15, (
            f"{where}: {actual!r} != {desired!r}"
        )
    else:
        assert actual == desired, f"{where}: {actual!r} != {desired!r}"
