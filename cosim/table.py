"""The run table: its columns (generated from :class:`cosim.sample.Sample`), their units, and an
atomic streaming CSV writer."""

from __future__ import annotations

from pathlib import Path

from cosim.atomic import AtomicFile
from cosim.phases import PHASE_NAMES, STOPPED
from cosim.sample import COLUMNS, columns_for

__all__ = ["COLUMNS", "PHASES", "AtomicCsvWriter", "columns_for", "unit_of"]

#: phase codes written to the ``phase`` column
PHASES = (*PHASE_NAMES, STOPPED)


def unit_of(column: str) -> str:
    """Unit of a column name."""
    for name, unit, _ in COLUMNS:
        if name == column:
            return unit
    if column.startswith("preview_") and column.endswith("_N"):
        return "N"
    raise KeyError(column)


class AtomicCsvWriter(AtomicFile):
    """A run table written through :class:`cosim.atomic.AtomicFile`: the header, then one line
    per :meth:`write`; it appears at ``path`` only on :meth:`commit`.

    An interrupted or failed run leaves no partial file: on an exception (or without
    :meth:`commit`) the temporary file is deleted. Lines are gathered and handed to the file
    :data:`ROWS_PER_WRITE` at a time (one file write for many rows; the file buffers its
    writes anyway, so nothing reaches the disk sooner either way), and all of them on
    :meth:`commit`.
    """

    #: lines gathered before they go to the file together
    ROWS_PER_WRITE = 256

    def __init__(self, path: str | Path, header: list[str]) -> None:
        super().__init__(path)
        super().write(",".join(header) + "\n")
        self._rows: list[str] = []

    def write(self, line: str) -> None:
        """Write one pre-formatted line (without the newline)."""
        rows = self._rows
        rows.append(line)
        if len(rows) >= self.ROWS_PER_WRITE:
            self._flush_rows()

    def _flush_rows(self) -> None:
        if self._rows:
            self._f.write("\n".join(self._rows) + "\n")
            self._rows.clear()

    def commit(self) -> Path:
        """Write the gathered lines, then close and move the file into place."""
        self._flush_rows()
        return super().commit()
