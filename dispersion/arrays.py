"""Small array helpers for the engine's hot path.

The engine steps every rocket together, so each step is a few hundred numpy calls on arrays of
one chunk's rows, and a call's fixed cost counts as much as its work at a few thousand rows.
``numpy.clip`` goes through a Python wrapper (about 2.5 us a call here against 1.5 us for the
two ufuncs it amounts to); it is called some 20 times per step.
"""

from __future__ import annotations

import numpy as np

__all__ = ["clip"]

_maximum, _minimum = np.maximum, np.minimum


def clip(x, low, high):
    """``numpy.clip(x, low, high)`` for arrays or scalars, the same values (NaN stays NaN),
    without the wrapper's overhead."""
    return _minimum(_maximum(x, low), high)
