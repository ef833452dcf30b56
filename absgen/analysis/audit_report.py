"""The physics audit in ``report.md`` and ``summary.json``: what ``absgen compare`` writes of it.

Every seeded solve (``timing.SolveRecord.audit``) and the motion solve of each formulation
(``motion.Motion.audit``) carry an ``AuditSummary``; this module renders them: a subsection of
section 4 (one line per formulation, then one row per solve with its worst position, velocity and
energy errors, failing intervals and PASS/FAIL), the audit columns of section 6, the caveat of
section 8 and the JSON form of a record. It reads the ``Comparison`` (``comparison``) and writes
with the table helpers (``markdown``); ``report`` and ``summary`` import it.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

from absgen.analysis.audits import AuditSummary
from absgen.analysis.comparison import ORDER, Comparison
from absgen.model.types import FORMULATIONS
from absgen.analysis.markdown import md_table, sig
from absgen.analysis.timing import SolveRecord, TimingStats
from absgen.runtime.audit import ENERGY_TOLERANCE, POSITION_TOLERANCE


def record_dict(record: SolveRecord) -> dict[str, Any]:
    """A solve record for summary.json, its audit with verdict and energy percentage."""
    return {**asdict(record), "audit": None if record.audit is None else record.audit.as_dict()}


def energy_text(a: AuditSummary) -> str:
    """``+28.2 J (85.7 %)``: the worst energy error and its share of the energy scale."""
    if not math.isfinite(a.energy_error):
        return "n/a"
    return f"{a.energy_error:+.3g} J ({sig(a.energy_percent)} %)"


def audit_cells(a: AuditSummary | None) -> list[str]:
    """Verdict, worst position error, worst velocity error, worst energy error, failing intervals."""
    if a is None:
        return ["not audited", "", "", "", ""]
    return [a.verdict, sig(a.position_error), sig(a.velocity_error), energy_text(a),
            f"{a.failing}/{a.intervals}"]


AUDIT_HEADERS = ["audit", "worst position error", "worst velocity error", "worst energy error",
                 "failing intervals"]


def _iqr(q: Any) -> str:
    return f"{sig(q.median)} [{sig(q.q1)}, {sig(q.q3)}]"


def _stats_row(form: str, s: TimingStats) -> list[Any]:
    return [form, f"{s.audit_passed}/{s.audited}", _iqr(s.audit_position_error),
            _iqr(s.audit_energy_percent)]


def section_audit(c: Comparison) -> str:
    """The audit of every seeded solve (a subsection of section 4), or "" without audits."""
    audited = [r for r in c.records if r.audit is not None]
    if not audited or c.timing is None:
        return ""
    first = audited[0].audit
    rows = [[r.seed, r.formulation, r.status_name, r.iterations, *audit_cells(r.audit)]
            for r in sorted(c.records, key=lambda r: (r.seed, FORMULATIONS.index(r.formulation)))]
    return "\n".join([
        "### The physics audit of every solve", "",
        ("Each returned motion re-simulated interval by interval with an accurate integrator of the "
        "true dynamics under the scheme's own control interpolation (`Result.audit()`, "
        f"`absgen.runtime.audit`; collocation `{first.scheme}`). Errors are the worst over the "
        "intervals, in joint space (rad, or m for a translation; rad/s, m/s); the energy error is "
        "the energy from nowhere of the worst interval (change of mechanical energy minus the work "
        "of actuators and contacts), with its share of the motion's energy scale. PASS: every "
        f"interval within {first.position_tolerance:g} (1 mm / 1 mrad) and "
        f"{100 * first.energy_tolerance:g} % of the energy scale. The audit says whether a "
        "motion is physical at this mesh, not which formulation is faster: both formulations are "
        "discretised alike, so their audits differ only through the optima they reach."), "",
        ("Converged solves that pass, and the median [IQR] over the converged solves of the worst "
         "position error and of the worst energy error (% of the energy scale):"), "",
        md_table(["formulation", "pass", "worst position error", "worst energy error %"],
                 [_stats_row(f, c.timing[f]) for f in c.formulations]), "",
        md_table(["seed", "formulation", "status", "iterations", *AUDIT_HEADERS], rows), "",
    ])


def audit_caveat(c: Comparison) -> str | None:
    """The answer's note on the audit: how many converged solves pass, and what that means."""
    if not c.timing or not any(c.timing[f].audited for f in ORDER):
        return None
    parts = [f"{f} {c.timing[f].audit_passed} of {c.timing[f].audited}" for f in ORDER]
    worst = {f: c.timing[f].audit_position_error.median for f in ORDER}
    text = (f"Physics audit (section 4) of the converged solves: {', '.join(parts)} pass "
            f"(position ≤ {POSITION_TOLERANCE:g}, energy ≤ {100 * ENERGY_TOLERANCE:g} %); median "
            f"worst position error {sig(worst['absolute'])} (absolute) and {sig(worst['relative'])} "
            "(relative).")
    if not any(c.timing[f].audit_passed for f in ORDER):
        text += (" None of these motions is physical at this mesh, so the timings compare solvers "
                 "of a too-coarse discretisation: a finer mesh or a higher-order scheme "
                 "(`--nodes`, `--scheme`) changes every number above.")
    return text


def terminal_line(c: Comparison) -> str | None:
    """One line for the terminal: converged solves that pass the audit, per formulation."""
    if not c.timing or not any(c.timing[f].audited for f in ORDER):
        return None
    parts = [f"{f} {c.timing[f].audit_passed}/{c.timing[f].audited} PASS (median worst position "
             f"error {sig(c.timing[f].audit_position_error.median)}, energy "
             f"{sig(c.timing[f].audit_energy_percent.median)} %)" for f in ORDER]
    return "audit of the converged solves: " + "; ".join(parts)
