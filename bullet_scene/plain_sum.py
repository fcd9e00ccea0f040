"""Left-to-right float sums, the same on every Python version.

CPython 3.12 made ``sum()`` of floats compensated (Neumaier), so the same sum of the same
numbers differs in the last bits between 3.11 and 3.12+. The run tables are pinned bit for bit
(the compiled contact law reproduces these totals, the URDF's inertias feed the physics), so
the sums that reach them are written as plain additions in order, which every version does
alike (and which 3.11's ``sum()`` did).
"""

from __future__ import annotations

import operator
from collections.abc import Iterable
from functools import reduce

__all__ = ["plain_sum"]


def plain_sum(values: Iterable[float], start: float = 0) -> float:
    """``start + v0 + v1 + ...`` in order, uncompensated (Python 3.11's ``sum()``)."""
    return reduce(operator.add, values, start)
