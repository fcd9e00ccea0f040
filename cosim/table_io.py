"""Atomic writing of pandas tables (a failed write leaves no partial file)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from cosim.atomic import atomic_path

__all__ = ["write_csv_atomic"]


def write_csv_atomic(df: pd.DataFrame, path: Path, **kwargs: object) -> Path:
    """``df.to_csv`` through :func:`cosim.atomic.atomic_path`."""
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, lineterminator="\n", **kwargs)  # type: ignore[arg-type]
    return path
