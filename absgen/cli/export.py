"""``absgen export``: a saved result as a CSV or Parquet table at a fixed rate, with a JSON sidecar.

The table is ``Result.samples`` (absgen.runtime.samples: the scheme's own interpolation between
collocation points); the sidecar (``FILE.json`` beside ``FILE.csv``: ``FILE.csv.json``) says what
each column holds and in which unit, which model (name and hash) and which scheme made it.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import click

from absgen._version import __version__
from absgen.cli.common import (
    UsageProblem,
    check_writable_file,
    err,
    error_text,
    load_model_file,
    load_result_file,
    load_solver_folder,
    recorded_model,
    refuse_inputs_as_outputs,
    write_all_atomically,
)

FORMATS = {".csv": "csv", ".parquet": "parquet"}
SIDECAR_FORMAT = "absgen-export/1"
PARQUET_INSTALL = "pip install 'absgen[export]' (in a source checkout: pip install '.[export]')"


@click.command("export")
@click.argument("result_file", metavar="RESULT.npz", type=click.Path(dir_okay=False))
@click.option("--out", "-o", "table", required=True, type=click.Path(dir_okay=False),
              metavar="FILE.csv|FILE.parquet", help="The table; its suffix picks the format. A "
              "sidecar FILE.csv.json (or FILE.parquet.json) is written beside it.")
@click.option("--rate", type=float, metavar="HZ",
              help="Samples per second: rows at t = 0, 1/HZ, 2/HZ, … up to the motion's end "
                   "(default: one row per collocation point, the solution's own values).")
@click.option("--model", type=click.Path(exists=True, dir_okay=False), metavar="MODEL.yaml",
              help="The model file of RESULT: the contact positions (needed when the model has "
                   "contacts) and, without --solver, the joint angles. Default: the file `absgen "
                   "solve MODEL.yaml --save` recorded in RESULT, if it still describes the same robot.")
@click.option("--solver", type=click.Path(exists=True, file_okay=False), metavar="DIR",
              help="The generated folder that solved RESULT: its compiled joint-space maps give "
                   "the joint angles.")
@click.option("--force", is_flag=True, help="Replace FILE and its sidecar if they exist.")
def export_command(result_file: str, table: str, rate: float | None, model: str | None,
                   solver: str | None, force: bool) -> None:
    """Write a result saved by `absgen solve --save` as a table a controller can read.

    One row per sample, one named column per quantity, SI units:

    \b
      t                          s        time since the start
      q.<coordinate>, v.<…>, a.<…>        the formulation's coordinates, rates, accelerations
      joint.<coordinate>, joint_rate.<…>  joint angles (rad) or positions (m), and their rates
      u.<actuated coordinate>    N*m (N)  actuator torques (forces on a prismatic joint)
      force.<contact>.x|y|z      N        ground force on each contact, world axes
      position.<contact>.x|y|z   m        each contact point in the world (needs --model)

    Between collocation points the values follow the collocation scheme's own polynomials
    (implicit Euler: states on straight lines, u held from the interval's end; trapezoidal:
    quadratic states, linear u; Hermite–Simpson: cubic states, quadratic u; Radau IIA: the
    cubic through its points, quadratic u), not straight lines; at a point they are the
    solution's own values. The sidecar FILE.csv.json lists every column with its unit and meaning,
    the model's name and hash, the formulation, the scheme and the rate (docs/export.md).

    \b
    Examples:
      absgen solve generated/pendulum4 --save swing.npz
      absgen export swing.npz --rate 100 --solver generated/pendulum4 --out swing.csv
      absgen solve examples/monoped3d.yaml --save drop.npz
      absgen export drop.npz --rate 200 --model examples/monoped3d.yaml --out drop.parquet

    \b
    An existing FILE or sidecar is never replaced without --force. Parquet needs pyarrow:
    pip install 'absgen[export]'. In Python: Result.samples(rate, model) and, with pandas,
    Result.to_frame(rate, model).
    Exit status: 0 ok, 1 user error (bad or missing file, option or value; nothing written).
    """
    out_path = Path(table)
    kind = FORMATS.get(out_path.suffix.lower())
    if kind is None:
        raise UsageProblem(f"--out {table}: expected a .csv or .parquet file name (the suffix picks "
                           f"the format), e.g. {out_path.with_suffix('.csv')}")
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise UsageProblem(f"--rate: expected a number of samples per second > 0 (e.g. 100), got {rate}")
    sidecar = out_path.with_name(out_path.name + ".json")
    check_writable_file(out_path, "--out")
    check_writable_file(sidecar, "--out (sidecar)")
    for path in (out_path, sidecar):
        if path.exists() and not force:
            raise UsageProblem(f"--out {table}: {path} exists; pass --force to replace it or choose "
                               "another file name")
    refuse_inputs_as_outputs({"--out": out_path, "--out (sidecar)": sidecar},
                             {"RESULT": result_file, "--solver": solver, "--model": model})
    if kind == "parquet":
        _require_pyarrow()
    result = load_result_file(result_file, "RESULT")
    loaded = load_model_file(model) if model else None
    if model is None and _needs_model(result.layout, solver):
        model, loaded = (recorded_model(result, result_file, "the contact positions") if result.layout.get("contacts")
                         else recorded_model(result, result_file, "the joint angles", " or --solver DIR"))
        refuse_inputs_as_outputs({"--out": out_path, "--out (sidecar)": sidecar}, {"--model": model})
    if solver:
        try:
            result.attach(load_solver_folder(solver))
        except ValueError as exc:
            raise UsageProblem(f"--solver {solver}: {error_text(exc)}") from None
    try:
        samples = result.samples(rate, loaded)
    except (KeyError, ValueError) as exc:
        text = error_text(exc).replace("Result.to_frame(model=...), ", "")
        if text.startswith("model: "):
            text = f"--model {model}: {text[len('model: '):]}"
        raise UsageProblem(f"{result_file}: {text}") from None
    meta = sidecar_entry(result, samples, rate, Path(result_file), out_path, kind, solver)
    writes = [(out_path, lambda tmp: (write_csv if kind == "csv" else write_parquet)(samples, tmp), "--out"),
              (sidecar, lambda tmp: tmp.write_text(json.dumps(meta, indent=2) + "\n"), "--out (sidecar)")]
    write_all_atomically(writes)
    err.print(f"wrote {out_path} ({samples.rows} rows × {len(samples.columns)} columns) and {sidecar}",
              markup=False)


def _needs_model(layout: dict[str, Any], solver: str | None) -> bool:
    """Whether the table needs the model file: for contact positions, or for joint angles that
    are not q itself when no --solver gives its compiled maps."""
    return bool(layout.get("contacts")) or (not layout.get("joints_are_q") and solver is None)


def write_csv(samples: Any, path: Path) -> None:
    """A header of column names, then one row per sample, every number written so that it reads
    back to the same double (repr)."""
    names = list(samples.columns)
    values = [samples.columns[n] for n in names]
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(names)
        for i in range(samples.rows):
            writer.writerow([repr(float(column[i])) for column in values])


def write_parquet(samples: Any, path: Path) -> None:
    """One float64 column per quantity; each column's unit also in its Parquet field metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    fields = [pa.field(n, pa.float64(), metadata={"unit": samples.units[n]}) for n in samples.columns]
    table = pa.Table.from_arrays([pa.array(samples.columns[n]) for n in samples.columns],
                                 schema=pa.schema(fields))
    pq.write_table(table, path)


def _require_pyarrow() -> None:
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        raise UsageProblem(f"--out: Parquet needs pyarrow, which is not installed: {PARQUET_INSTALL}; "
                           "or write a .csv") from None


def sidecar_entry(result: Any, samples: Any, rate: float | None, source: Path, table: Path,
                  kind: str, solver: str | None) -> dict[str, Any]:
    """What the table holds: its columns (name, unit, meaning), the model, scheme and rate."""
    from absgen.runtime.samples import coordinate_units, interpolation_of

    lay = result.layout
    scheme = interpolation_of(lay)
    _, units_known = coordinate_units(lay, "coordinates")
    entry: dict[str, Any] = {
        "format": SIDECAR_FORMAT,
        "absgen_version": __version__,
        "table": table.name,
        "table_format": kind,
        "result": str(source),
        "rows": samples.rows,
        "rate_hz": rate,
        "samples": "every collocation point" if rate is None else f"t = k / {rate:g} s up to the end",
        "duration_s": float(result.t[-1]),
        "model": lay.get("model"),
        "model_sha256": lay.get("model_sha256"),
        "model_inputs": lay.get("inputs", []),
        "dimension": int(lay.get("dimension", 2)),
        "formulation": lay.get("formulation"),
        "scheme": {"name": scheme.scheme, "tau": list(scheme.tau),
                   "control_interpolation": scheme.control_interpolation,
                   "control_points": list(scheme.points),
                   "intervals": (lay["N"] - 1) // scheme.stride,
                   "mesh": lay.get("mesh")},
        "interpolation": "controls, accelerations and forces: the Lagrange polynomial through the "
                         "scheme's control points; q and v: the collocation polynomial x0 + h ∫ of "
                         "that polynomial of v and a; at a collocation point, the solution's values",
        "status": result.status_name,
        "objective": result.objective,
        "columns": [{"name": n, "unit": samples.units[n], "description": samples.descriptions[n]}
                    for n in samples.columns],
    }
    if not units_known:
        entry["units_note"] = ("this result's layout records no coordinate units (built before "
                               "they were recorded): q units read from the names (.x/.y/.z in m, "
                               "the rest in rad)")
    if lay.get("model_sha256") is None:
        entry["model_sha256_note"] = "built before layouts recorded the model's hash; rebuild to get it"
    if solver:
        entry["solver"] = str(solver)
    return entry
