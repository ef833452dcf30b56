"""A sweep's folder on disk, written so that a kill at any instant leaves a consistent table.

    OUT/sweep.json              what is swept (grid, seeds, options, the solver's build hash)
    OUT/solutions/t000012.npz   each finished solve (``Result.load`` reads it), with its row
    OUT/rows/t000012.json       each finished solve's table row: the commit record
    OUT/results.parquet         the table (results.csv without pyarrow), rebuilt from rows/

Every file is written to a hidden temporary name in its own folder and renamed over its final
name (``os.replace``, atomic on POSIX), so a reader sees a whole file or none. A solve is
finished once its row exists; the row is written after its solution, and a solution whose row
is missing (a kill between the two renames) gets its row back from the copy the .npz carries,
so reopening never redoes a finished solve. results.parquet is a cache of rows/: it is
rewritten (atomically) every few seconds and at the end; rows/ is the truth on resume.

A killed process loses nothing it committed (the kernel keeps what was written). Rows and
solutions are not fsync'ed one by one (that cost ~5 ms per file here, as much as a small solve),
so an operating-system crash or power cut may lose the last results or leave a renamed file
empty: reopening checks every row (whole JSON) and solution (a whole zip archive) and drops
a broken pair, whose solve then runs again. sweep.json and the table are fsync'ed.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from absgen.analysis.audits import SWEEP_COLUMNS

SPEC = "sweep.json"
ROWS = "rows"
SOLUTIONS = "solutions"
PARQUET = "results.parquet"
CSV = "results.csv"

BASE_COLUMNS = ("task", "point", "seed", "start")
RESULT_COLUMNS = ("status", "status_name", "success", "objective", "iterations", "solve_time",
                  "wall_time", "constr_viol", "dual_inf", *SWEEP_COLUMNS, "warm_from", "worker",
                  "solution")
"""Columns after the grid's: Ipopt's status, the objective, iterations, the C solve time and the
wall time of the whole task on its worker (s), the largest bound violation and dual
infeasibility at the returned point, the physics audit of the returned motion (``audit``: PASS
or FAIL; the worst position error, rad or m; velocity error, rad/s or m/s; energy error, J, and
in % of the energy scale; failing intervals: ``absgen.analysis.audits``; None when not audited),
the task a warm start came from, where it ran, and the .npz of its solution relative to OUT."""

_RESULT_SCALARS = ("status", "status_name", "iterations", "objective", "constr_viol", "dual_inf",
                   "solve_time", "eval_time")


class SweepStoreError(ValueError):
    """OUT holds another sweep, or cannot be written."""


def has_pyarrow() -> bool:
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def atomic_write(path: Path, data: bytes, durable: bool = True) -> None:
    """Write ``data`` to ``path`` so that ``path`` is either its old content or all of ``data``;
    ``durable``: also flush it to the disk before the rename (survives an OS crash)."""
    tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            if durable:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:  # after a failed write or rename (``path`` a folder, say) no temporary stays behind
        tmp.unlink(missing_ok=True)


def task_name(task: int) -> str:
    return f"t{task:06d}"


class SweepStore:
    """The folder OUT of one sweep: open (or resume) it, commit finished solves, write the table."""

    def __init__(self, out: Path, spec: Mapping[str, Any], columns: list[str]) -> None:
        self.out = out
        self.columns = list(BASE_COLUMNS) + list(columns) + list(RESULT_COLUMNS)
        self.rows: dict[int, dict[str, Any]] = {}
        self._open(spec)

    # ------------------------------------------------------------------ open / resume

    def _open(self, spec: Mapping[str, Any]) -> None:
        try:
            (self.out / ROWS).mkdir(parents=True, exist_ok=True)
            (self.out / SOLUTIONS).mkdir(exist_ok=True)
        except OSError as exc:
            raise SweepStoreError(f"{self.out}: cannot create the sweep folder ({exc.strerror})") from None
        text = json.dumps(spec, sort_keys=True, indent=1)
        spec_path = self.out / SPEC
        if spec_path.exists():
            try:
                old = json.loads(spec_path.read_text())
            except ValueError:
                old = None
            if old != json.loads(text):
                raise SweepStoreError(f"{self.out} holds another sweep ({_difference(old, spec)}); "
                                      "give another --out, or delete that folder to start over")
        else:
            atomic_write(spec_path, text.encode())
        self._check_table_writable()
        self._remove_temporaries()
        self._drop_broken_solutions()
        self._recover_rows()
        for path in sorted((self.out / ROWS).glob("t*.json")):
            row = _read_row(path)
            if row is None or not _whole_zip(self.out / SOLUTIONS / f"{path.stem}.npz"):
                path.unlink()  # an OS crash cut it short: this solve runs again
                (self.out / SOLUTIONS / f"{path.stem}.npz").unlink(missing_ok=True)
                continue
            self.rows[int(row["task"])] = row

    def _check_table_writable(self) -> None:
        """The table is written after the last solve: refuse now, not then, a table path that
        is a folder or cannot be written (and a sweep folder that cannot take new files)."""
        path = self.table_path()
        if path.is_dir():
            raise SweepStoreError(f"{path}: is a folder, but the sweep writes its table there; "
                                  "remove it or give another --out")
        if not os.access(self.out, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
            raise SweepStoreError(f"{path}: not writable (permission denied); give another --out")

    def _remove_temporaries(self) -> None:
        """Temporary files of a killed writer: never renamed, so never part of the sweep."""
        for folder in (self.out, self.out / ROWS, self.out / SOLUTIONS):
            for tmp in folder.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    def _drop_broken_solutions(self) -> None:
        for npz in (self.out / SOLUTIONS).glob("t*.npz"):
            if not _whole_zip(npz):
                npz.unlink()
                (self.out / ROWS / f"{npz.stem}.json").unlink(missing_ok=True)

    def _recover_rows(self) -> None:
        """Give a solution whose row is missing its row back (from the copy inside the .npz)."""
        for npz in (self.out / SOLUTIONS).glob("t*.npz"):
            row_path = self.out / ROWS / f"{npz.stem}.json"
            if row_path.exists():
                continue
            with np.load(npz) as data:
                row = json.loads(str(data["row"]))
            atomic_write(row_path, json.dumps(row).encode(), durable=False)

    # ------------------------------------------------------------------------ commit

    def commit(self, row: dict[str, Any], result: Mapping[str, Any], layout: Mapping[str, Any],
               seed: int | None) -> dict[str, Any]:
        """Save a finished solve: its solution (.npz, readable by ``Result.load``), then its row."""
        name = task_name(int(row["task"]))
        row = {**row, "solution": f"{SOLUTIONS}/{name}.npz"}
        meta = {k: result[k] for k in _RESULT_SCALARS}
        meta["evaluations"] = result["evaluations"]
        meta["seed"] = seed
        buffer = _npz_bytes(x=result["x"], g=result["g"], lam_g=result["lam_g"], lam_x=result["lam_x"],
                            params=result["params"], meta=json.dumps(meta),
                            layout=json.dumps(layout), row=json.dumps(_plain(row)))
        atomic_write(self.out / row["solution"], buffer, durable=False)
        atomic_write(self.out / ROWS / f"{name}.json", json.dumps(_plain(row)).encode(), durable=False)
        self.rows[int(row["task"])] = row
        return row

    def solution(self, task: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, lam_g, lam_x) of finished task ``task`` (for a warm start)."""
        with np.load(self.out / SOLUTIONS / f"{task_name(task)}.npz") as data:
            return np.array(data["x"]), np.array(data["lam_g"]), np.array(data["lam_x"])

    # ------------------------------------------------------------------------- table

    def table_path(self) -> Path:
        return self.out / (PARQUET if has_pyarrow() else CSV)

    def write_table(self) -> Path:
        """Rewrite the table from the committed rows, atomically; returns its path."""
        rows = [self.rows[k] for k in sorted(self.rows)]
        path = self.table_path()
        if path.suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pylist([{c: r.get(c) for c in self.columns} for r in rows],
                                         schema=_schema(self.columns))
            sink = pa.BufferOutputStream()
            pq.write_table(table, sink)
            data = sink.getvalue().to_pybytes()
        else:
            data = _csv_bytes(self.columns, rows)
        try:
            atomic_write(path, data)
        except OSError as exc:
            raise SweepStoreError(f"{path}: cannot write the table ({exc.strerror or exc}); the "
                                  f"solutions are in {self.out / SOLUTIONS}, and running the same "
                                  "command again rewrites it") from None
        return path


def _read_row(path: Path) -> dict[str, Any] | None:
    """A row file's row, or None when it is not a whole JSON row."""
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) and isinstance(row.get("task"), int) else None


def _whole_zip(path: Path) -> bool:
    """True when ``path`` ends with a zip end-of-central-directory record (.npz files are zips
    without comments, so the record is the last 22 bytes): a cut-short file does not."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() < 22:
                return False
            f.seek(-22, os.SEEK_END)
            return f.read(4) == b"PK\x05\x06"
    except OSError:
        return False


def _schema(columns: Iterable[str]) -> Any:
    import pyarrow as pa

    kinds = {"task": pa.int64(), "point": pa.int64(), "seed": pa.int64(), "start": pa.string(),
             "status": pa.int64(), "status_name": pa.string(), "success": pa.bool_(),
             "iterations": pa.int64(), "warm_from": pa.int64(), "worker": pa.string(),
             "solution": pa.string(), "audit": pa.string(), "audit_failing": pa.int64()}
    return pa.schema([(c, kinds.get(c, pa.float64())) for c in columns])


def _csv_bytes(columns: list[str], rows: list[Mapping[str, Any]]) -> bytes:
    import io

    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(columns)
    for r in rows:
        writer.writerow(["" if r.get(c) is None else r.get(c) for c in columns])
    return text.getvalue().encode()


def _npz_bytes(**arrays: Any) -> bytes:
    import io

    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _plain(value: Any) -> Any:
    """JSON-ready copy: numpy scalars to Python, NaN and ±inf to None (JSON has no NaN)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _difference(old: Any, new: Mapping[str, Any]) -> str:
    if not isinstance(old, Mapping):
        return f"its {SPEC} is unreadable"
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    return "differs in: " + ", ".join(keys)


def read_table(out: str | Path) -> list[dict[str, Any]]:
    """The rows of a sweep folder (from rows/, the commit records), sorted by task."""
    folder = Path(out) / ROWS
    rows = [json.loads(p.read_text()) for p in folder.glob("t*.json")]
    return sorted(rows, key=lambda r: r["task"])
