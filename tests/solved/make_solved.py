"""Write the stored solutions of tests/test_solved3d.py: build each example, solve it by its route,
and save x, the multipliers, the parameters and what produced them.

    .venv/bin/python tests/solved/make_solved.py                       # every case (about 90 min)
    .venv/bin/python tests/solved/make_solved.py quadruped3d absolute  # one
    .venv/bin/python tests/solved/make_solved.py quadruped3d_sprint relative --result last.npz

A route is a list of solves, each warm-started from the one before (the first from the
generated solver's default start, the straight line), each with the model's own Ipopt options
and the step's, and with the step's parameter overrides: ``("solve", options)`` or
``("raise_penalty", weight, options)``, which solves again with the contact penalty weight
``penalty_weight`` raised to ``weight`` (the quadruped sprint's optimum at the file's 1000
still has a normal force of 4.45 N on a foot 17 mm up; at 1e5 the relaxed complementarity is
exact to 1e-11, docs/benchmarks.md, "Spatial quadruped", "Sprint, solved"). The route,
every step's status, iterations and solve time, and the commit go into the file's ``meta``.

``--result FILE[,FILE…]`` stores results saved by ``Result.save`` / ``absgen solve --save``
instead of solving: one per step of this route, computed already (the sprint's route takes half
an hour per formulation), the last one stored; the meta records each step and says so. The test
module never trusts this script: it checks each file against the NLP transcribed today and
against its own kinematics.

``--from-stored`` re-solves each case from its stored file instead of from the straight line:
the file's x and multipliers, carried onto today's layout as they were before issue 19 (item 4)
gave the first node its ``start_point`` block (node 0's dynamics rows dropped, a_0, u_0, T_c,0
and the forces of node 0 held at 0, s_0 tied to s_1), a warm start of the same problem at the
same parameters. The meta says so (``source``) and keeps the earlier file's meta (``previous``,
with ``first_node``: the values the earlier file had at node 0 in the entries now held at 0).

    .venv/bin/python tests/solved/make_solved.py quadruped3d relative --from-stored
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import absgen
from absgen.runtime import Result

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent.parent / "examples"

LONG = {"max_iter": 20000}
"""The sprint needs about 3000 iterations (Ipopt's default cap is 3000)."""

ROUTES: dict[tuple[str, str], list[tuple[Any, ...]]] = {
    ("monoped3d_sprint", "absolute"): [("solve", {})],
    ("monoped3d_sprint", "relative"): [("solve", {})],
    ("quadruped3d", "absolute"): [("solve", {})],
    ("quadruped3d", "relative"): [("solve", {})],
    ("quadruped3d_sprint", "absolute"): [("solve", LONG)],
    ("quadruped3d_sprint", "relative"): [("solve", LONG), ("raise_penalty", 1e5, LONG)],
}
"""(example, formulation) → its route (see the module docstring)."""


def commit() -> str:
    """The absgen commit the solution was made with (and whether the tree had changes)."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=HERE, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "absgen", "templates", "examples"],
                               capture_output=True, text=True, cwd=HERE, check=True).stdout.strip()
        return rev + ("+changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def record(result: Result) -> dict[str, Any]:
    return {"status": result.status_name, "iterations": result.iterations,
            "solve_time": round(result.solve_time, 2), "objective": result.objective}


def solve(solver: absgen.Solver, route: list[tuple[Any, ...]], label: str) -> tuple[Result, list[dict[str, Any]]]:
    """Run a route's steps on ``solver``; (last result, one record per step)."""
    result, records = None, []
    for step in route:
        params = None
        if step[0] == "raise_penalty":
            params = {b["name"]: result.param(b["name"]).copy() for b in result.layout["params"]}
            params["penalty_weight"] = np.array([step[1]])
        result = solver.solve(params=params, guess=result, options=step[-1])
        records.append(record(result))
        print(f"{label} {step[:-1]}: {records[-1]}", flush=True)
        if not result.success:
            break
    return result, records


def save(example: str, form: str, result: Result, records: list[dict[str, Any]], source: str,
         extra: dict[str, Any] | None = None) -> Path:
    """Write the case's file (compressed npz: x, lam_g, lam_x, params, meta)."""
    meta = {"example": f"examples/{example}.yaml", "formulation": form,
            "route": [list(step) for step in ROUTES[(example, form)]], "steps": records, "source": source,
            "status": result.status_name, "iterations": result.iterations, "objective": result.objective,
            "commit": commit(), "made": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), **(extra or {})}
    path = HERE / f"{example}_{form}.npz"
    with open(path, "wb") as f:
        np.savez_compressed(f, x=result.x, lam_g=result.lam_g, lam_x=result.lam_x, params=result.params,
                            meta=json.dumps(meta))
    return path


def from_file(example: str, form: str, path: Path) -> Result:
    """A saved result, refused unless it is this case's problem (model name, formulation, sizes)."""
    result = Result.load(path)
    lay = result.layout
    if (lay.get("model"), lay.get("formulation")) != (example, form):
        raise SystemExit(f"{path}: a result of {lay.get('model')} ({lay.get('formulation')}), not {example} ({form})")
    return result


def from_stored(solver: absgen.Solver, path: Path) -> tuple[Any, dict[str, np.ndarray], dict[str, Any]]:
    """The stored file at ``path`` as a warm Start of ``solver``'s problem (see the module
    docstring): x with the start_point entries at 0, its multipliers by block, the dropped
    dynamics instance at node 0 and the new start_point rows at 0; its parameters by name; and
    the file's meta."""
    from absgen.runtime.blocks import held_at_start
    from absgen.runtime.result import Start

    lay = solver.layout
    stored = np.load(path)
    x, lam_x = stored["x"].copy(), stored["lam_x"].copy()
    if x.size != lay["n_x"]:
        raise SystemExit(f"{path}: n_x {x.size}, today's layout {lay['n_x']}")
    nodes = x.reshape(lay["N"], lay["nz"])
    z = lam_x.reshape(lay["N"], lay["nz"])
    held = held_at_start(lay)
    names = [f"{b['name']}.{n}" for b in lay["node"] for n in b["names"]]
    first = {names[i]: float(nodes[0, i]) for i in held}  # what the earlier file had there
    nodes[0, held], z[0, held] = 0.0, 0.0
    if any(b["name"] == "s" for b in lay["node"]):  # s_0 = s_1: the first point's time scale is tied
        s = next(b for b in lay["node"] if b["name"] == "s")["offset"]
        nodes[0, s], z[0, s] = nodes[1, s], 0.0
    lam_g, offset = np.zeros(lay["n_g"]), 0
    for c in lay["constraints"]:
        count = c["count"] + (1 if c["name"] == "dynamics" and c["first"] == 1 else 0)
        if c["name"] == "start_point":
            continue  # new rows: no multipliers stored
        old = stored["lam_g"][offset:offset + count * c["rows"]].reshape(count, c["rows"])
        lam_g[c["offset"]:c["offset"] + c["count"] * c["rows"]] = old[count - c["count"]:].ravel()
        offset += count * c["rows"]
    if offset != stored["lam_g"].size:
        raise SystemExit(f"{path}: {stored['lam_g'].size} stored multipliers, {offset} mapped")
    start = Start(dict(lay), nodes.ravel(), lam_g, z.ravel(), ("x", "lam_g", "lam_x"), (), solver)
    params = {b["name"]: stored["params"][b["offset"]:b["offset"] + b["size"]] for b in lay["params"]}
    return start, params, {**json.loads(str(stored["meta"])), "first_node": first}


def main(argv: list[str]) -> int:
    result_files: list[Path] = []
    warm = "--from-stored" in argv
    argv = [a for a in argv if a != "--from-stored"]
    if "--result" in argv:
        i = argv.index("--result")
        result_files, argv = [Path(f) for f in argv[i + 1].split(",")], argv[:i] + argv[i + 2:]
    wanted = [tuple(argv[i:i + 2]) for i in range(0, len(argv), 2)] if argv else list(ROUTES)
    unknown = [w for w in wanted if w not in ROUTES]
    if unknown or (result_files and len(wanted) != 1):
        print(f"expected case(s) among {list(ROUTES)} (one with --result), got {wanted}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="absgen-solved-") as tmp:
        for example, form in wanted:
            if result_files:
                steps = [from_file(example, form, path) for path in result_files]
                result, records = steps[-1], [record(r) for r in steps]
                source = "saved results " + ", ".join(path.name for path in result_files)
                extra = {}
            else:
                name = f"{example}_{form}"
                absgen.build(EXAMPLES / f"{example}.yaml", form, out=tmp, name=name)
                solver = absgen.load(Path(tmp) / name)
                if warm:
                    start, params, previous = from_stored(solver, HERE / f"{example}_{form}.npz")
                    result = solver.solve(params=params, guess=start, options=ROUTES[(example, form)][-1][-1])
                    records = [record(result)]
                    print(f"{name} from stored: {records[-1]}", flush=True)
                    source = (f"warm-started from the stored {name}.npz of commit {previous.get('commit')} "
                              "(issue 19: node 0's start_point), same parameters")
                    extra = {"previous": previous}
                else:
                    result, records = solve(solver, ROUTES[(example, form)], name)
                    source, extra = "solved by this script", {}
            if not result.success:
                print(f"{example} {form}: not solved ({result.status_name}); nothing written", file=sys.stderr)
                return 1
            print(f"wrote {save(example, form, result, records, source, extra)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
