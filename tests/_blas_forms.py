"""Where a compiled path's test needs numpy's rounding reproduced (issue 16).

Some compiled paths reproduce the rounding of numpy's BLAS or SIMD loops: the JR3 filter's
matmul (``Jr3Sensor._mode``), the preview estimator's complex multiply and its keys along the
tangent (``cosim.preview_estimator._FUSED``, ``_ALONG``) and the truth probe's 2-vector dot
(``cosim.observers._DOT_MODE``). Each probes numpy (at import, or per sensor) and, where no
form it knows matches, leaves the work to numpy: the runs give the same tables, only slower.
Their tests compare the compiled path with numpy's, so they need a form found.

On the machine the forms were verified on (x86-64, numpy's own OpenBLAS running its SkylakeX
kernels: where the committed tables were made) a probe that finds nothing is a regression, and
those tests run and fail. Anywhere else they are skipped with the reason, instead of failing a
correct install whose numpy rounds in another form.
"""

from __future__ import annotations

import platform

import numpy as np  # noqa: F401  (loads numpy's OpenBLAS, which threadpoolctl then sees)
import pytest
from threadpoolctl import threadpool_info

__all__ = ["VERIFIED", "needs_form", "require_form"]


def _verified_machine() -> bool:
    """x86-64 with numpy's OpenBLAS on its SkylakeX kernels (the forms' verified machine)."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return False
    return any(lib.get("internal_api") == "openblas" and "numpy" in lib.get("filepath", "")
               and lib.get("architecture") == "SkylakeX" for lib in threadpool_info())


#: whether this is the machine the forms were verified on (there a missing form fails)
VERIFIED = _verified_machine()


def _reason(what: str) -> str:
    return (f"{what}: numpy on this machine rounds in a form the compiled path does not "
            "reproduce, so runs use the numpy path (the same tables, slower); nothing compiled "
            "to compare")


def needs_form(found: object, what: str) -> pytest.MarkDecorator:
    """A mark: skip unless the probe ``found`` a form (None: it did not) or this is the
    verified machine (where the test then runs, and fails)."""
    return pytest.mark.skipif(found is None and not VERIFIED, reason=_reason(what))


def require_form(found: object, what: str) -> None:
    """:func:`needs_form` inside a test, for a probe made in the test (a sensor's)."""
    if found is None and not VERIFIED:
        pytest.skip(_reason(what))
