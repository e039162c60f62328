"""The recorded signals of a run."""

from __future__ import annotations

import csv
import ctypes
import fnmatch
import gzip
import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ...atomic import replacing
from .compiled import library
from .errors import ConfigurationError, suggest


class Result:
    """Every recorded signal at every communication point.

    Columns are named ``component.variable``; ``time`` is separate.  A run
    that stopped early has ``complete`` false and its reason in ``error``.
    ``step_size`` is the interval the points were recorded at, where the run says it.
    """

    def __init__(self, names: Sequence[str], time: np.ndarray, data: np.ndarray,
                 error: str | None = None, step_size: float | None = None) -> None:
        self.names = list(names)
        self.step_size = step_size
        self.time = np.asarray(time, dtype=float)
        self.data = np.asarray(data, dtype=float).reshape(len(self.time), len(self.names))
        self.error = error
        self._index = {n: i for i, n in enumerate(self.names)}

    @property
    def complete(self) -> bool:
        return self.error is None

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.data[:, self._index[name]]
        except KeyError:
            raise KeyError(f"no signal {name!r} in the result") from None

    def __len__(self) -> int:
        return len(self.time)

    def to_structured(self) -> np.ndarray:
        """A numpy structured array with a field ``time`` and one per signal."""
        out = np.empty(len(self.time), dtype=[("time", float)] + [(n, float) for n in self.names])
        out["time"] = self.time
        for i, n in enumerate(self.names):
            out[n] = self.data[:, i]
        return out

    def to_dataframe(self):  # noqa: ANN201 - pandas is an optional dependency
        """A pandas DataFrame with a column ``time`` and one per signal (needs pandas)."""
        import pandas as pd
        frame = pd.DataFrame(self.data, columns=self.names)
        frame.insert(0, "time", self.time)
        return frame

    def every(self, k: int) -> Result:
        """Every ``k``-th point (0, k, 2k, …), as an output interval of k steps records them."""
        return Result(self.names, self.time[::k], self.data[::k], self.error,
                      None if self.step_size is None else self.step_size * k)

    def select(self, patterns: Sequence[str]) -> Result:
        """The columns matching any of the glob ``patterns`` (``plant.*``, ``estimator.F?``), in their order.

        A pattern that matches nothing is refused, with the closest names.
        """
        for pattern in patterns:
            if not fnmatch.filter(self.names, pattern):
                raise ConfigurationError(f"no output matches {pattern!r}{suggest(pattern, self.names)}")
        keep = [i for i, name in enumerate(self.names) if any(fnmatch.fnmatchcase(name, p) for p in patterns)]
        return Result([self.names[i] for i in keep], self.time, self.data[:, keep], self.error, self.step_size)

    def write(self, path: Path | str) -> Path:
        """Write the result in the format its name ends with: ``.csv``, ``.csv.gz`` or ``.parquet``.

        CSV and gzipped CSV are `write_csv`'s text.  Parquet (needs pyarrow,
        ``pip install 'quadcosim[parquet]'``) holds the same columns, with the
        reason of an incomplete run in the file's metadata under ``incomplete run``.
        """
        path = Path(path)
        if path.name.endswith(".csv.gz"):
            with replacing(path) as temporary, gzip.open(temporary, "wb", compresslevel=6) as f:
                self._write_csv_text(f)
        elif path.suffix == ".parquet":
            try:
                import pyarrow as pa
                import pyarrow.parquet as pq
            except ImportError:
                raise ConfigurationError("parquet needs pyarrow: pip install 'quadcosim[parquet]'") from None
            table = pa.table({"time": self.time, **{n: self.data[:, i] for i, n in enumerate(self.names)}})
            if not self.complete:
                table = table.replace_schema_metadata({"incomplete run": self.error})
            with replacing(path) as temporary:
                pq.write_table(table, temporary)
        else:
            self.write_csv(path)
        return path

    def write_csv(self, path: Path | str) -> Path:
        """Write ``time`` and every signal; an incomplete run starts with a ``#`` line saying why.

        The file appears whole or not at all: it is written under a temporary
        name and renamed.
        """
        path = Path(path)
        with replacing(path) as temporary, temporary.open("wb") as f:
            self._write_csv_text(f)
        return path

    def _write_csv_text(self, f: BinaryIO) -> None:
        names = io.StringIO()  # a name with a comma or a quote is quoted, as RFC 4180 says
        csv.writer(names, lineterminator="\n").writerow(["time", *self.names])
        header = "" if self.complete else f"# incomplete run: {self.error}\n"
        f.write((header + names.getvalue()).encode())
        for first in range(0, len(self.time), _CSV_BLOCK):  # a block at a time: no copy of the whole record
            last = first + _CSV_BLOCK
            f.write(format_csv(np.column_stack([self.time[first:last], self.data[first:last]])))


#: Rows formatted per call of the formatter, which bounds the memory it needs.
_CSV_BLOCK = 8192
_CSV = library("_csv_writer")
#: Whether the C formatter was built; without it, `format_csv` formats in Python.
COMPILED_CSV = _CSV is not None
if COMPILED_CSV:
    _format_csv = _CSV.quadcosim_format_csv
    _format_csv.restype = ctypes.c_int64
    _format_csv.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64,
                            ctypes.c_void_p]
    _CSV.quadcosim_csv_field_width.restype = ctypes.c_int64
    _FIELD_WIDTH = _CSV.quadcosim_csv_field_width()


def format_csv(table: np.ndarray, compiled: bool | None = None, shortest: int = 1) -> bytes | memoryview:
    """CSV lines of a 2-D table, ``nan`` for NaN.  Each value of the first ``shortest`` columns (the time) is
    written in the fewest of 15, 16 or 17 significant digits that read back as the same double (``0.1``, not
    ``0.10000000000000001``); each other value as ``"%.17g"``, which reads back exactly too, at a third of the
    cost (a noisy signal needs 16 or 17 digits anyway).

    Formatted in C by as many threads as this process may use cores or, where
    the C extension was not built (or ``compiled`` is false), by Python's
    ``%`` formatting, to the same text.  Neither depends on the locale.
    """
    table = np.ascontiguousarray(table, dtype=float)
    rows, columns = table.shape
    if compiled is None:
        compiled = COMPILED_CSV
    if not compiled:
        few = _fewest_digits(table[:, :shortest])
        line = ",".join(["%s"] * min(shortest, columns) + ["%.17g"] * max(0, columns - shortest)) + "\n"
        return "".join([line % (*head, *rest) for head, rest in zip(few.tolist(), table[:, shortest:].tolist())
                        ]).encode()
    text = np.empty(rows * columns * _FIELD_WIDTH, dtype=np.uint8)
    length = _format_csv(table.ctypes.data, rows, columns, shortest, len(os.sched_getaffinity(0)), text.ctypes.data)
    if length < 0:
        raise MemoryError(f"formatting {rows} rows of CSV")
    return memoryview(text)[:length]


def _fewest_digits(table: np.ndarray) -> np.ndarray:
    """Each value of ``table`` as the text of the fewest of 15, 16 or 17 significant digits that read back as it
    (fewer for a subnormal, which may need any number), ``nan`` for NaN: the C writer's, value for value."""
    text = np.char.mod("%.15g", table).astype("<U24")  # room for 17 digits
    for digits in (16, 17):
        redo = (text.astype(float) != table) & ~np.isnan(table)
        if not redo.any():
            break
        text[redo] = np.char.mod(f"%.{digits}g", table[redo])
    subnormal = (table != 0) & (np.abs(table) < np.finfo(float).tiny)
    for i, j in zip(*np.nonzero(subnormal)):
        text[i, j] = next(t for t in (f"%.{d}g" % table[i, j] for d in range(1, 18)) if float(t) == table[i, j])
    return text
