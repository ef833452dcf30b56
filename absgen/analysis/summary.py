"""``summary.json`` of one comparison, and the measured answer it ends with.

``summary(comparison)`` is the machine-readable form of a ``Comparison`` (every number, NaN
written as null); ``answer`` holds the headline numbers and the verdict, whose rule is
``verdict``; report.md states the same answer in words (``report.answer_sentence``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from absgen.analysis.audit_report import record_dict
from absgen.analysis.comparison import ORDER, QUESTION, TIE_BAND, Comparison, SweepRow
from absgen.analysis.counts import OpCount, reduction
from absgen.analysis.sizes import ProblemSize, ratios
from absgen.analysis.sparsity import ContactPattern, HessianPattern, Pattern
from absgen.analysis.timing import SolveRecord, TimingStats
from absgen.model.types import Model

# ---------------------------------------------------------------------------- the answer


def _find(counts: list[OpCount], key: str) -> int | None:
    return next(c.operations for c in counts if c.key == key)


def coriolis_total(patterns: list[HessianPattern]) -> int:
    """Numerically non-zero entries of all links' Coriolis Hessians together."""
    return sum(p.nnz_numeric for p in patterns)


def answer(c: Comparison) -> dict[str, Any]:
    """The headline numbers and the verdict (rule: see ``verdict``)."""
    size_ratio = ratios(c.sizes["absolute"], c.sizes["relative"])
    rel_hess = coriolis_total(c.hessians["relative"])
    out: dict[str, Any] = {
        "cv_fewer_operations_percent": reduction(_find(c.terms["absolute"], "Cv"),
                                                 _find(c.terms["relative"], "Cv")),
        "kernel_hessian_fewer_operations_percent": reduction(
            _find(c.kernels["absolute"], "dynamics.hess"), _find(c.kernels["relative"], "dynamics.hess")),
        "coriolis_hessians_sparser_percent":
            100.0 * (rel_hess - coriolis_total(c.hessians["absolute"])) / rel_hess if rel_hess else None,
        "n_x_ratio": size_ratio["variables"], "n_g_ratio": size_ratio["constraints"],
        "nnz_jac_ratio": size_ratio["nnz_jac"], "nnz_hess_ratio": size_ratio["nnz_hess"],
        "median_solve_time_ratio": None, "median_time_per_iteration_ratio": None,
        "median_iterations_ratio": None, "iqr_overlap": None, "paired": None,
        "verdict": "not measured",
    }
    if c.timing:
        out.update(timing_answer(c.timing["absolute"], c.timing["relative"]))
        out["paired"] = paired(c.records)
    return out


def paired(records: Sequence[SolveRecord]) -> dict[str, int]:
    """Seed-by-seed comparison (same seed = same physical start in both formulations): of the
    seeds where both converged, how many absolute solved faster and in fewer iterations."""
    by_seed: dict[int, dict[str, SolveRecord]] = {}
    for r in records:
        by_seed.setdefault(r.seed, {})[r.formulation] = r
    both = [d for d in by_seed.values() if all(f in d and d[f].success for f in ORDER)]
    return {"both_converged": len(both),
            "absolute_faster": sum(d["absolute"].solve_time < d["relative"].solve_time for d in both),
            "absolute_fewer_iterations": sum(
                d["absolute"].iterations < d["relative"].iterations for d in both)}


def verdict(ratio: float | None, overlap: bool) -> str:
    """The verdict from the median solve-time ratio (absolute / relative) and IQR overlap.

    Absolute wins (loses) only if its median is more than TIE_BAND faster (slower) AND the
    interquartile ranges do not overlap; otherwise the difference is not resolved by this many
    random starts and there is no clear winner (the direction of the medians is still named).
    """
    if ratio is None:
        return "undecided (no converged solves in one formulation)"
    if abs(ratio - 1) <= TIE_BAND:
        return f"no clear winner here (medians within ±{100 * TIE_BAND:.0f} %)"
    direction = "faster" if ratio < 1 else "slower"
    if overlap:
        return (f"no clear winner here (absolute's median is {direction}, but the solve-time "
                "IQRs overlap)")
    return "absolute wins here" if ratio < 1 else "absolute loses here"


def timing_answer(a: TimingStats, r: TimingStats) -> dict[str, Any]:
    """Ratios of medians, whether the solve-time IQRs overlap, and the verdict."""
    ratio = _ratio(a.solve_time.median, r.solve_time.median)
    overlap = not (a.solve_time.q3 < r.solve_time.q1 or r.solve_time.q3 < a.solve_time.q1)
    return {"median_solve_time_ratio": ratio,
            "median_time_per_iteration_ratio": _ratio(a.time_per_iteration.median,
                                                      r.time_per_iteration.median),
            "median_iterations_ratio": _ratio(a.iterations.median, r.iterations.median),
            "iqr_overlap": overlap, "verdict": verdict(ratio, overlap)}


def _ratio(a: float, b: float) -> float | None:
    if math.isnan(a) or math.isnan(b) or b == 0:
        return None
    return a / b


# ---------------------------------------------------------------------------- summary.json


def summary(c: Comparison) -> dict[str, Any]:
    """Every number of the comparison as JSON-ready data."""
    return {
        "question": QUESTION,
        "model": _model_info(c.model),
        **c.run,
        "operation_counts": {
            "method": "CasADi SX Function with {'cse': True}; n_instructions() minus "
                      "OP_INPUT, OP_OUTPUT and OP_CONST instructions",
            **{f: [asdict(x) for x in c.terms[f]] for f in c.formulations},
            "kernels": {f: [asdict(x) for x in c.kernels[f]] for f in c.formulations},
        },
        "coriolis_hessians": {"variables": c.variables,
                              **{f: [_pattern_dict(p) for p in c.hessians[f]] for f in c.formulations}},
        "contacts": {"note": c.contact_note,
                     **{f: [_contact_dict(p) for p in c.contact_patterns[f]] for f in c.formulations}},
        "sizes": {**{f: _size_dict(c.sizes[f]) for f in c.formulations},
                  "ratio_absolute_over_relative": ratios(c.sizes["absolute"], c.sizes["relative"])},
        "timing": None if c.timing is None else {
            **{f: c.timing[f].as_dict() for f in c.formulations}, "records": _records(c)},
        "sweep": None if c.sweep is None else [_sweep_dict(row) for row in c.sweep],
        "motion": None if c.motions is None else {f: m.as_dict() for f, m in c.motions.items()},
        "figures": c.figures,
        "answer": answer(c),
    }


def _records(c: Comparison) -> list[dict[str, Any]]:
    """Every solve record, its audit with verdict (``audit_report.record_dict``)."""
    return [record_dict(r) for r in c.records]


def _model_info(model: Model) -> dict[str, Any]:
    return {"name": model.name, "source": model.source, "dimension": model.dimension,
            "bodies": len(model.bodies), "joints": model.n_joints,
            "actuated": len(model.actuated_joints), "nodes": model.task.nodes}


def _pattern_dict(p: HessianPattern) -> dict[str, Any]:
    return {"link": p.link + 1, "nnz_numeric": p.nnz_numeric, "nnz_structural": p.nnz_structural,
            "dependencies": p.n_dependencies, "mean_row_nnz": p.mean_row_nnz,
            "numeric": p.numeric.astype(int).tolist(), "structural": p.structural.astype(int).tolist(),
            "depends_on": p.depends_on.astype(int).tolist()}


def _matrix_dict(p: Pattern) -> dict[str, Any]:
    return {"nnz_numeric": p.nnz_numeric, "nnz_structural": p.nnz_structural,
            "numeric": p.numeric.astype(int).tolist(), "structural": p.structural.astype(int).tolist()}


def _contact_dict(p: ContactPattern) -> dict[str, Any]:
    return {"contact": p.name, "jacobian": _matrix_dict(p.jacobian),
            "height_hessian": _matrix_dict(p.height_hessian)}


def _size_dict(s: ProblemSize) -> dict[str, Any]:
    return {"N": s.N, "nz": s.nz, **s.totals(), "per_node": s.per_node(),
            "blocks": [asdict(b) for b in s.blocks]}


def _sweep_dict(row: SweepRow) -> dict[str, Any]:
    return {**asdict(row), "stats": {f: row.stats[f].as_dict() for f in ORDER}}


def _json_safe(value: Any) -> Any:
    """NaN and infinities → None, recursively, so the file is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def write_summary(c: Comparison, path: Path) -> Path:
    """Write ``summary(c)`` as indented strict JSON."""
    path.write_text(json.dumps(_json_safe(summary(c)), indent=1, allow_nan=False) + "\n")
    return path
