"""The recorded signals of a run."""

from __future__ import annotations

import csv
import ctypes
import fnmatch
import gzip
import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ...atomic import replacing
from .compiled import library
from .errors import ConfigurationError, suggest


class Result:
    """Every recorded signal at every communication point.

    Columns are named ``component.variable``; ``time`` is separate, in seconds.  A run
    that stopped early has ``complete`` false and its reason in ``error``.
    ``step_size`` is the interval the points were recorded at, where the run says it.
    ``units`` and ``descriptions`` are each column's as its FMU declares them ("" where none).
    """

    def __init__(self, names: Sequence[str], time: np.ndarray, data: np.ndarray,
                 error: str | None = None, step_size: float | None = None,
                 units: Mapping[str, str] | None = None, descriptions: Mapping[str, str] | None = None) -> None:
        self.names = list(names)
        self.step_size = step_size
        self.units = {n: (units or {}).get(n, "") for n in self.names}
        self.descriptions = {n: (descriptions or {}).get(n, "") for n in self.names}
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
                      None if self.step_size is None else self.step_size * k, self.units, self.descriptions)

    def select(self, patterns: Sequence[str]) -> Result:
        """The columns matching any of the glob ``patterns`` (``plant.*``, ``estimator.F?``), in their order.

        A pattern that matches nothing is refused, with the closest names.
        """
        for pattern in patterns:
            if not fnmatch.filter(self.names, pattern):
                raise ConfigurationError(f"no output matches {pattern!r}{suggest(pattern, self.names)}")
        keep = [i for i, name in enumerate(self.names) if any(fnmatch.fnmatchcase(name, p) for p in patterns)]
        return Result([self.names[i] for i in keep], self.time, self.data[:, keep], self.error, self.step_size,
                      self.units, self.descriptions)

    def write(self, path: Path | str) -> Path:
        """Write the result in the format its name ends with: ``.csv``, ``.csv.gz``, ``.parquet`` or ``.mat``.

        CSV and gzipped CSV are `write_csv`'s text.  Parquet (needs pyarrow,
        ``pip install pyarrow``) holds the same columns, each field's unit in its
        metadata under ``unit``, and the reason of an incomplete run in the file's
        metadata under ``incomplete run``.  MAT is `write_mat`'s.
        """
        path = Path(path)
        if path.suffix == ".mat":
            self.write_mat(path)
        elif path.name.endswith(".csv.gz"):
            with replacing(path) as temporary, gzip.open(temporary, "wb", compresslevel=6) as f:
                self._write_csv_text(f)
        elif path.suffix == ".parquet":
            try:
                import pyarrow as pa
                import pyarrow.parquet as pq
            except ImportError:
                raise ConfigurationError("parquet needs pyarrow: pip install pyarrow (the extra [parquet] of "
                                         "quadcosim)") from None
            fields = [pa.field(n, pa.float64(), metadata={"unit": u} if u else None)
                      for n, u in [("time", "s"), *self.units.items()]]
            table = pa.table([self.time, *self.data.T], schema=pa.schema(fields))
            if not self.complete:
                table = table.replace_schema_metadata({"incomplete run": self.error})
            with replacing(path) as temporary:
                pq.write_table(table, temporary)
        else:
            self.write_csv(path)
        return path

    def write_csv(self, path: Path | str) -> Path:
        """Write ``time`` and every signal: a header of the names, then a ``# units:`` line (each column's unit,
        comma-separated, ``s`` for time: numpy and ``pandas.read_csv(..., comment="#")`` skip it), then a row per
        point.  An incomplete run starts with a ``#`` line saying why.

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
        units = ",".join(["s", *self.units.values()])
        header = "" if self.complete else f"# incomplete run: {self.error}\n"
        f.write((header + names.getvalue() + f"# units: {units}\n").encode())
        for first in range(0, len(self.time), _CSV_BLOCK):  # a block at a time: no copy of the whole record
            last = first + _CSV_BLOCK
            f.write(format_csv(np.column_stack([self.time[first:last], self.data[first:last]])))

    def write_mat(self, path: Path | str) -> Path:
        """Write a MAT file (version 4) as Dymola and OpenModelica write their results ("Atrajectory" 1.1,
        ``binTrans``), which DyMat, BuildingsPy and MATLAB read.

        ``name`` and ``description`` hold each variable (``time`` first) a column each, the description ending
        in its unit in brackets (``Position x [m]``); ``dataInfo`` places each in ``data_2``, a row per
        variable and a column per point; ``data_1`` holds time's first and last values.  An incomplete run's
        reason is the text ``incomplete_run``.  Written whole or not at all, as `write_csv`.
        """
        from scipy.io import savemat  # scipy: loaded for this format only

        path = Path(path)
        names = ["time", *self.names]
        descriptions = ["Time [s]", *(" ".join(filter(None, [self.descriptions[n], f"[{u}]" if u else ""]))
                                     for n, u in self.units.items())]
        info = np.array([[0, 1, 0, -1], *([2, k + 2, 0, -1] for k in range(len(self.names)))], dtype=np.int32).T
        matrices = {"Aclass": _text_matrix(["Atrajectory", "1.1", "", "binTrans"], by_column=False),
                    "name": _text_matrix(names), "description": _text_matrix(descriptions),
                    "dataInfo": np.ascontiguousarray(info),
                    "data_1": np.array([[self.time[0], self.time[-1]] if len(self.time) else [0.0, 0.0]]),
                    "data_2": np.ascontiguousarray(np.vstack([self.time, self.data.T]))}
        if not self.complete:
            matrices["incomplete_run"] = _text_matrix([self.error], by_column=False)
        with replacing(path) as temporary:
            savemat(temporary, matrices, format="4")
        return path


def read_result(path: Path | str) -> Result:
    """The result in a file that `Result.write` wrote, in any of its formats, with each column's unit and an
    incomplete run's reason (and, from a MAT file, each column's description).  A file it cannot read is a
    `ConfigurationError` naming it."""
    path = Path(path)
    try:
        if path.suffix == ".mat":
            return _read_mat(path)
        if path.suffix == ".parquet":
            return _read_parquet(path)
        return _read_csv(path)
    except (OSError, ValueError, KeyError, IndexError) as error:
        raise ConfigurationError(f"cannot read the result file {path}: {error}") from None


def _read_csv(path: Path) -> Result:
    opener = gzip.open if path.name.endswith(".gz") else open
    with opener(path, "rt", newline="") as f:
        text = f.read()
    comments = [line.rstrip("\r") for line in text.split("\n", 3)[:3] if line.startswith("#")]  # the first lines
    error = next((line[len("# incomplete run: "):] for line in comments if line.startswith("# incomplete run: ")),
                 None)
    units = next((line[len("# units: "):].split(",") for line in comments if line.startswith("# units: ")), [])
    body = io.StringIO(text)
    header = next(csv.reader(line for line in body if not line.startswith("#")))
    if header[:1] != ["time"]:
        raise ValueError(f"its header does not start with time: {header[:3]}")
    table = np.loadtxt(body, delimiter=",", comments="#", ndmin=2).reshape(-1, len(header))
    return Result(header[1:], table[:, 0], table[:, 1:], error, units=dict(zip(header[1:], units[1:])))


def _read_parquet(path: Path) -> Result:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    names = table.column_names[1:]
    units = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema}
    error = (table.schema.metadata or {}).get(b"incomplete run")
    return Result(names, table.column(0).to_numpy(), np.column_stack([table.column(n).to_numpy() for n in names]),
                  error.decode() if error else None, units=units)


def _read_mat(path: Path) -> Result:
    from scipy.io import loadmat

    mat = loadmat(path, chars_as_strings=False)
    columns = ["".join(column).rstrip() for column in zip(*mat["name"])]
    descriptions = ["".join(column).rstrip() for column in zip(*mat["description"])]
    rows = [abs(int(k)) - 1 for k in mat["dataInfo"][1]]
    units = {n: d[d.rindex("[") + 1:-1] if d.endswith("]") else "" for n, d in zip(columns, descriptions)}
    described = {n: d[:d.rindex("[")].rstrip() if d.endswith("]") else d for n, d in zip(columns, descriptions)}
    error = "".join(mat["incomplete_run"][0]).rstrip() if "incomplete_run" in mat else None
    data = mat["data_2"][rows[1:]].T
    return Result(columns[1:], mat["data_2"][0], data, error, units=units, descriptions=described)


def _text_matrix(texts: Sequence[str], by_column: bool = True) -> np.ndarray:
    """A MAT character matrix of ``texts``, padded with blanks: a text per column, or per row."""
    width = max([1, *map(len, texts)])
    rows = np.array([list(text.ljust(width)) for text in texts])
    return np.ascontiguousarray(rows.T if by_column else rows)  # scipy writes a version 4 matrix in C order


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
