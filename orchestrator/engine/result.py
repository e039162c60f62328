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
        ``pip install pyarrow``) holds the same columns, with the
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
                raise ConfigurationError("parquet needs pyarrow: pip install pyarrow (the extra [parquet] of "
                                         "quadcosim)") from None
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
#: What the C formatter writes (``_csv_writer.c``'s STYLE_*): `repr`'s text, or printf's ``"%.17g"``.
STYLE_REPR, STYLE_PRINTF = 0, 1
#: Whether the C formatter was built; without it, `format_csv` formats in Python.
COMPILED_CSV = _CSV is not None
if COMPILED_CSV:
    _format_csv = _CSV.quadcosim_format_csv
    _format_csv.restype = ctypes.c_int64
    _format_csv.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64,
                            ctypes.c_void_p]
    _CSV.quadcosim_csv_field_width.restype = ctypes.c_int64
    _FIELD_WIDTH = _CSV.quadcosim_csv_field_width()


def format_csv(table: np.ndarray, compiled: bool | None = None, style: int = STYLE_REPR,
               threads: int | None = None) -> bytes | memoryview:
    """CSV lines of a 2-D table, each value as Python's `repr` writes it: the fewest significant digits that read
    back as the same double and, of those, the closest (``0.1``, not ``0.10000000000000001``; ``nan``, ``inf``).

    Formatted in C by as many threads as this process may use cores (Schubfach's shortest digits,
    ``_csv_writer.c``) or, where the C extension was not built (or ``compiled`` is false), by `repr`
    itself, to the same text.  Neither depends on the locale.  ``style=STYLE_PRINTF`` has the C writer
    print ``"%.17g"`` instead, and ``threads`` limits its threads: ``benchmarks/bench_process.py`` measures
    the two against each other.
    """
    table = np.ascontiguousarray(table, dtype=float)
    rows, columns = table.shape
    if compiled is None:
        compiled = COMPILED_CSV
    if not compiled:
        return "".join([",".join(map(repr, row)) + "\n" for row in table.tolist()]).encode()
    text = np.empty(rows * columns * _FIELD_WIDTH, dtype=np.uint8)
    threads = len(os.sched_getaffinity(0)) if threads is None else threads
    length = _format_csv(table.ctypes.data, rows, columns, style, threads, text.ctypes.data)
    if length < 0:
        raise MemoryError(f"formatting {rows} rows of CSV")
    return memoryview(text)[:length]
