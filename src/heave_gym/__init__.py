"""heave_gym: an offshore hydraulic crane with a swinging payload on a heaving platform.

The physics lives in :mod:`heave_gym.model` (batched, numba-compiled), its parameters in
:mod:`heave_gym.params`.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
