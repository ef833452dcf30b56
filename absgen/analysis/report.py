"""``report.md`` of one comparison: each figure with a caption, the tables behind it, the machine,
versions and options, and last the answer to the seed chapter's question for this model as
measured here.

``markdown(comparison)`` is the whole report, one ``section_*`` function per section;
``write_report`` writes it beside ``summary.json`` (``summary``), whose ``answer`` the last
section puts into words. The tables' cells are formatted by ``markdown``, the physics audit's
parts by ``audit_report``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from absgen.analysis.audit_report import (
    AUDIT_HEADERS,
    audit_caveat,
    audit_cells,
    section_audit,
)
from absgen.analysis.comparison import ORDER, QUESTION, TIE_BAND, Comparison
from absgen.analysis.counts import OpCount, reduction
from absgen.analysis.markdown import count, fmt, less, md_table, percent, sig
from absgen.analysis.sizes import ProblemSize, ratios
from absgen.analysis.summary import answer, timing_answer, write_summary
from absgen.analysis.timing import TimingStats


def _figure(c: Comparison, key: str, caption: str) -> str:
    """A Markdown image with its caption, or nothing if the figure was not made."""
    if key not in c.figures:
        return ""
    return f"![{caption}]({c.figures[key]})\n\n*{caption}*\n"


def _reduction_cell(a: OpCount, r: OpCount) -> str:
    """The last column of the counts table: a percentage, "constant", or why n/a."""
    if a.operations is None:
        return a.note
    if a.operations == r.operations == 0:
        return "equal: constant, no operations"
    if a.operations == r.operations:
        return "equal"
    return less(reduction(a.operations, r.operations), "fewer", "more")


def section_counts(c: Comparison) -> str:
    """Operation counts of every term and of the compiled dynamics kernel."""
    rows = []
    for group in ("terms", "kernels"):
        counts = getattr(c, group)
        for a, r in zip(counts["absolute"], counts["relative"]):
            rows.append([f"{a.key}: {a.description}", a.operations, r.operations,
                         _reduction_cell(a, r)])
    return "\n".join([
        "## 1. Operation counts (seed fig. 3.1)", "",
        "Counted as the number of instructions of a CasADi SX Function with option "
        "`{\"cse\": True}` whose only output is the expression, excluding `OP_INPUT`, `OP_OUTPUT` "
        "and `OP_CONST` instructions (every remaining scalar operation counts 1, sin as much as +). "
        "`inverse` is the form the solver compiles; `dynamics.*` are the per-node kernel functions "
        "(value, Jacobian, Hessian of λᵀg) that Ipopt calls.", "",
        "*absolute vs relative*: how many fewer (or more) operations absolute needs, in % of "
        "relative's.", "",
        md_table(["term", "absolute", "relative", "absolute vs relative"], rows), "",
        _figure(c, "operation_counts", "Operations per dynamics term (left) and per compiled "
                "dynamics kernel (right), absolute beside relative."),
    ])


def _row_name(c: Comparison, i: int) -> str:
    """Row i of C q̇ by its coordinate names (absolute / relative), or its number without them."""
    if not c.coordinates:
        return str(i + 1)
    a, r = c.coordinates["absolute"][i], c.coordinates["relative"][i]
    return f"q{i + 1}: {a}" if a == r else f"q{i + 1}: {a} / {r}"


def _sparsity_tables(c: Comparison) -> list[str]:
    """The Coriolis table: absolute beside relative row by row when both have the same
    coordinates' count, else one table per formulation (3D: absolute has more rows)."""
    A, R = c.hessians["absolute"], c.hessians["relative"]
    if len(A) == len(R):
        rows = [[_row_name(c, a.link), a.nnz_numeric, r.nnz_numeric, a.nnz_structural, r.nnz_structural,
                 a.n_dependencies, r.n_dependencies, a.mean_row_nnz, r.mean_row_nnz]
                for a, r in zip(A, R)]
        return [md_table(["row of C q̇ (absolute / relative coordinate)", "nz abs", "nz rel",
                          "structural abs", "structural rel", "depends on abs", "depends on rel",
                          "per row abs", "per row rel"], rows)]
    tables = []
    for form, pats in (("absolute", A), ("relative", R)):
        names = c.coordinates.get(form) or [str(p.link + 1) for p in pats]
        rows = [[f"q{p.link + 1}: {names[p.link]}", p.nnz_numeric, p.nnz_structural, p.n_dependencies,
                 p.mean_row_nnz] for p in pats]
        rows.append(["all rows", sum(p.nnz_numeric for p in pats), sum(p.nnz_structural for p in pats),
                     None, None])
        tables += [f"{form.capitalize()} ({len(pats)} coordinates, Hessians {2 * len(pats)} × "
                   f"{2 * len(pats)}):", "",
                   md_table([f"row of C q̇ ({form})", "nz", "structural", "depends on", "per row"], rows), ""]
    return tables


def section_sparsity(c: Comparison) -> str:
    """Per-link Coriolis Hessian patterns: numeric and structural non-zeros, dependencies."""
    sizes = sorted({2 * len(c.hessians[f]) for f in ORDER})
    n = " or ".join(f"{k} × {k}" for k in sizes)
    return "\n".join([
        "## 2. Sparsity of the Coriolis Hessians (seed fig. 3.2)", "",
        f"For each row i of C q̇ (one per coordinate q_i; a link's angle in a chain), the {n} Hessian of (C q̇)_i with respect to (q, q̇). "
        "*numeric*: entries of the exact Hessian that are non-zero at random states; "
        "*structural*: CasADi's sparsity pattern, which is what generated code carries "
        "(it also keeps entries that are identically zero). *depends on*: how many of the "
        "variables (q, q̇) (C q̇)_i itself depends on. *per row*: mean numeric non-zeros per "
        "Hessian row.", "",
        *_sparsity_tables(c), "",
        _figure(c, "coriolis_spy", "Hessian of (C q̇)_i per coordinate q_i, absolute beside (or above) "
                "relative. Black: numerically non-zero; grey: structurally present but "
                "identically zero."),
        section_contacts(c),
    ])


def section_contacts(c: Comparison) -> str:
    """Contact Jacobian and contact-height Hessian non-zeros per contact, or why there are none."""
    head = f"Contact Jacobian and contact-height Hessian (seed fig. 3.3): {c.contact_note}.\n"
    if not c.contact_patterns["absolute"]:
        return head
    rows = [[a.name, a.jacobian.nnz_numeric, r.jacobian.nnz_numeric, a.height_hessian.nnz_numeric,
             r.height_hessian.nnz_numeric]
            for a, r in zip(c.contact_patterns["absolute"], c.contact_patterns["relative"])]
    return "\n".join([head, md_table(["contact", "J_L nz abs", "J_L nz rel", "∇²z_c nz abs",
                                      "∇²z_c nz rel"], rows), "",
                      _figure(c, "contact_spy", "Contact Jacobian J_L (rows: the contact's world "
                              f"{'x, y and z' if c.model.dimension == 3 else 'x and z'}; columns: q) "
                              "and Hessian of the contact height z_c per contact, absolute beside "
                              "(or above) relative; each formulation's own coordinates.")])


def section_sizes(c: Comparison) -> str:
    """NLP totals with ratios, one node's share, and every block."""
    a, r = c.sizes["absolute"], c.sizes["relative"]
    ratio = ratios(a, r)
    totals = [[k, a.totals()[k], r.totals()[k], ratio[k]] for k in a.totals()]
    node = [[k, a.per_node()[k], r.per_node()[k]] for k in a.per_node()]
    blocks = [[f"{b.name} ({s.formulation})", b.count, b.rows, b.jac, b.jac_numeric, b.hess,
               b.hess_numeric] for s in (a, r) for b in s.blocks]
    return "\n".join([
        "## 3. Problem size", "",
        f"N = {a.N} nodes. Totals as in each solver's `layout.json` (structural non-zeros; the "
        "Hessian is the lower triangle of each block summed over its instances).", "",
        md_table(["", "absolute", "relative", "absolute / relative"], totals), "",
        "One interior node's share (dynamics, defect, range-of-motion and effort blocks):", "",
        md_table(["per node", "absolute", "relative"], node), "",
        "Per block, one instance (*numeric*: entries non-zero at random inputs):", "",
        md_table(["block", "instances", "rows", "jac nnz", "jac numeric", "hess nnz",
                  "hess numeric"], blocks), "",
        _figure(c, "problem_sizes", "NLP totals per formulation."),
    ])


def section_formulations(c: Comparison) -> str:
    """All the measured formulations side by side (``absgen compare -f all``): sizes, sparsity,
    operation counts and, when solved, convergence, iterations and time; '' for the two."""
    forms = c.formulations
    if len(forms) <= 2:
        return ""
    def ops(counts: dict[str, list[OpCount]], form: str) -> dict[str, int | None]:
        return {x.key: x.operations for x in counts[form]}

    terms = {f: ops(c.terms, f) for f in forms}
    kernels = {f: ops(c.kernels, f) for f in forms}
    rows: list[list[Any]] = [["coordinates nq", *(len(c.coordinates[f]) for f in forms)]]
    rows += [[f"NLP {k}", *(c.sizes[f].totals()[k] for f in forms)] for k in c.sizes[forms[0]].totals()]
    rows += [["per node: variables", *(c.sizes[f].per_node().get("variables", "") for f in forms)]]
    rows += [[f"operations of {k}", *(fmt(terms[f].get(k)) for f in forms)]
             for k in dict.fromkeys(k for f in forms for k in terms[f])]
    rows += [[f"operations of kernel {k}", *(fmt(kernels[f].get(k)) for f in forms)]
             for k in dict.fromkeys(k for f in forms for k in kernels[f])]
    rows += [["Coriolis Hessians, numeric non-zeros", *(sum(p.nnz_numeric for p in c.hessians[f])
                                                         for f in forms)]]
    if c.timing:
        s = c.timing
        rows += [["converged from the random starts", *(f"{s[f].successes}/{s[f].solves}" for f in forms)],
                 ["iterations, median", *(count(s[f].iterations.median) for f in forms)],
                 ["solve time ms, median", *(sig(1e3 * s[f].solve_time.median) for f in forms)],
                 ["% in function evaluations, median", *(percent(100 * s[f].eval_fraction.median)
                                                          for f in forms)]]
    return "\n".join([
        "## 3b. The formulations side by side", "",
        f"{', '.join(forms)} (`--formulation all`; maximal coordinates: every body's centre of "
        "mass and a unit quaternion, the joints as constraint rows). Sections 1–3, the motion "
        "and the answer compare absolute and relative, the chapter's question; the timing "
        "(section 4), its figure and summary.json have every formulation; n/a: the "
        "formulation has no such term.", "",
        md_table(["", *forms], rows), "",
    ])


def _stats_rows(stats: dict[str, TimingStats]) -> list[list[Any]]:
    """One row per formulation: successes, then median [q1, q3] of each statistic."""
    def iqr(q: Any, scale: float = 1.0, fmt: Any = sig) -> str:
        return f"{fmt(scale * q.median)} [{fmt(scale * q.q1)}, {fmt(scale * q.q3)}]"

    return [[f, f"{s.successes}/{s.solves}", iqr(s.solve_time, 1e3), iqr(s.iterations, fmt=count),
             iqr(s.time_per_iteration, 1e3), iqr(s.eval_fraction, 100, percent),
             iqr(s.objective, fmt=lambda v: sig(v, 4)), sig(s.best_objective, 4)]
            for f, s in stats.items()]


STATS_HEADERS = ["formulation", "converged", "solve time ms, median [IQR]", "iterations",
                 "ms per iteration", "% in function evaluations", "objective", "best objective"]


def section_timing(c: Comparison) -> str:
    """Solve-time statistics of the random starts, or why there are none."""
    head = "## 4. Solve time from random starts (seed fig. 3.5)\n"
    if c.timing is None:
        return head + "\nNot measured: the run used `--skip-solve`.\n"
    o = c.run["options"]
    return "\n".join([
        head,
        f"Each formulation solved from the same {o['seeds_count']} seeded random guesses "
        f"(`Solver.random_guess(seed)`, seeds {o['seeds'][0]}…{o['seeds'][-1]}) with "
        f"{o['jobs']} parallel process(es). Time is Ipopt's wall-clock solve time as the "
        "generated C reports it; quartiles over converged solves only. *% in function "
        "evaluations*: share of the solve spent in the generated kernels (the part simpler "
        "dynamics can shrink; the rest is Ipopt, mostly sparse linear algebra). Random starts "
        "reach different local optima, hence the spread of objectives.", "",
        md_table(STATS_HEADERS, _stats_rows(c.timing)), "",
        _figure(c, "solve_times", "Solve time and iterations from random starts: circle = "
                "median, bar = interquartile range, dots = single converged solves."),
        section_audit(c),
    ])


def section_sweep(c: Comparison) -> str:
    """The sweep table (one row per n and formulation) and its figure, if there was a sweep."""
    if not c.sweep:
        return ""
    rows = []
    for row in c.sweep:
        for f in ORDER:
            s = row.stats[f]
            rows.append([row.n, f, row.n_x[f], row.cv_ops[f], row.coriolis_nnz[f], row.hess_ops[f],
                         row.nnz_hess[f], f"{s.successes}/{s.solves}",
                         sig(1e3 * s.solve_time.median), count(s.iterations.median),
                         sig(1e3 * s.time_per_iteration.median),
                         percent(100 * s.eval_fraction.median)])
    return "\n".join([
        "## 5. Sweep over the n-link chain", "",
        "n-link pendulum swing-up (`absgen.model.chain_model(n, torque_limit=25)`), same seeds "
        "and options as above. *C q̇ ops*: operations of C q̇; *Coriolis nz*: numeric non-zeros "
        "of all links' Coriolis Hessians; *hess kernel ops*: operations of the compiled dynamics "
        "Hessian kernel; *nnz hess*: the NLP's Hessian non-zeros.", "",
        md_table(["n", "formulation", "n_x", "C q̇ ops", "Coriolis nz", "hess kernel ops",
                  "nnz hess", "converged", "median ms", "median iterations", "ms per iteration",
                  "% in evaluations"], rows), "",
        _figure(c, "sweep_times", "Solve time, time per iteration and share of the solve spent "
                "in function evaluations against the number of links: circle = median, bar = IQR "
                "over converged random starts."),
    ])


def section_motion(c: Comparison) -> str:
    """The straight-line-guess solve of each formulation: table, trajectories and animation."""
    if not c.motions:
        return ""
    rows = [[f, m.status_name, m.iterations, sig(m.objective, 4), sig(1e3 * m.solve_time),
             *audit_cells(m.audit)] for f, m in c.motions.items()]
    return "\n".join([
        "## 6. The motion", "",
        "One solve per formulation from the deterministic straight-line guess, with its physics "
        "audit (as in section 4).", "",
        md_table(["formulation", "status", "iterations", "objective", "solve time ms", *AUDIT_HEADERS],
                 rows), "",
        _figure(c, "trajectories", "Joint angles and torques against time; solid absolute, "
                "dashed relative (joint angles in joint space for both)."),
        _figure(c, "animation", "Stick figure of both solutions, one frame per node."),
        _figure(c, "filmstrip", "Poses of both solutions overlaid, the earliest faintest."),
    ])


def section_run(c: Comparison) -> str:
    """Machine, versions and options of this run."""
    def rounded(v: Any) -> Any:  # load averages and the like: two decimals are what they mean
        if isinstance(v, float):
            return round(v, 2)
        return [rounded(x) for x in v] if isinstance(v, (list, tuple)) else v

    def kv(d: dict[str, Any]) -> str:
        return "\n".join(f"- {k}: `{rounded(v)}`" for k, v in d.items())

    return "\n".join(["## 7. Machine, versions, options", "", "Machine:", "", kv(c.run["machine"]),
                      "", "Versions:", "", kv(c.run["versions"]), "", "Options:", "",
                      kv(c.run["options"]), ""])


def _block(size: ProblemSize, name: str) -> Any:
    return next((b for b in size.blocks if b.name == name), None)


def answer_sentence(c: Comparison) -> str:
    """The one-line answer: headline numbers → verdict."""
    a = answer(c)
    timing = ("median solve time ratio (absolute / relative) "
              f"{fmt(a['median_solve_time_ratio'])}, per iteration "
              f"{fmt(a['median_time_per_iteration_ratio'])}, iterations "
              f"{fmt(a['median_iterations_ratio'])}" if c.timing else "solve time not measured")
    return (f"absolute: {less(a['cv_fewer_operations_percent'], 'fewer', 'more')} operations "
            f"in C q̇ ({less(a['kernel_hessian_fewer_operations_percent'], 'fewer', 'more')} in "
            "the compiled dynamics Hessian kernel), "
            f"{less(a['coriolis_hessians_sparser_percent'], 'sparser', 'denser')} Coriolis "
            f"Hessians (numeric non-zeros, all rows of C q̇), n_x ratio {fmt(a['n_x_ratio'])} (n_g {fmt(a['n_g_ratio'])}, Jacobian "
            f"nnz {fmt(a['nnz_jac_ratio'])}, Hessian nnz {fmt(a['nnz_hess_ratio'])}), {timing} "
            f"→ **{a['verdict']}**.")


def caveats(c: Comparison) -> list[str]:
    """What this measurement can and cannot show, derived from its own numbers."""
    a = answer(c)
    notes = []
    audit_note = audit_caveat(c)
    if c.timing:
        share = {f: c.timing[f].eval_fraction.median for f in ORDER}
        notes.append("Function evaluations take a median "
                     f"{percent(100 * share['absolute'])} % (absolute) and "
                     f"{percent(100 * share['relative'])} % (relative) of the solve time; fewer "
                     "operations can speed up only that share, the rest is Ipopt's own work, "
                     "which follows the iteration count and the sparsity of the KKT system.")
    if c.timing:
        sa, sr = c.timing["absolute"], c.timing["relative"]
        pair = a["paired"]
        notes.append(f"Convergence from the random starts: absolute {sa.successes}/{sa.solves}, "
                     f"relative {sr.successes}/{sr.solves}. Seed by seed (same physical start), "
                     f"of the {pair['both_converged']} starts both solved, absolute was faster "
                     f"on {pair['absolute_faster']} and needed fewer iterations on "
                     f"{pair['absolute_fewer_iterations']}. Iteration counts are deterministic; "
                     "times per iteration depend on the machine and its load.")
    if a["iqr_overlap"]:
        notes.append("The solve-time interquartile ranges of the two formulations overlap: with "
                     f"{c.run['options']['seeds_count']} random starts the difference is within "
                     "the start-to-start spread.")
    da, dr = _block(c.sizes["absolute"], "dynamics"), _block(c.sizes["relative"], "dynamics")
    if da and dr:
        notes.append("The per-term sparsity does not all reach the NLP: Ipopt sees the Hessian of "
                     "λᵀg summed over all rows of the dynamics, whose numeric non-zeros per node "
                     f"are {da.hess_numeric} (absolute) vs {dr.hess_numeric} (relative), "
                     f"structurally {da.hess} vs {dr.hess}; its Jacobian has {da.jac} vs {dr.jac}.")
    if c.model.dimension == 3:
        notes.append("In 3D the absolute formulation pays for its simpler dynamics with more "
                     f"variables (n_x ratio {fmt(a['n_x_ratio'])}) and constraints (n_g ratio "
                     f"{fmt(a['n_g_ratio'])}): three world angles per body, held together by "
                     "joint constraint rows and their constraint torques (seed §3.2.2).")
    if c.model.dimension == 2:
        notes.append("In 2D the absolute formulation adds no variables for revolute joints (n_x "
                     f"ratio {fmt(a['n_x_ratio'])}; a prismatic joint adds an angle held by one "
                     "constraint row) and only range-of-motion constraints where joints have "
                     "ranges. The \"many-fold increase in problem size\" is a 3D effect (two extra "
                     "angles, rates, accelerations and constraint torques per rotary joint, seed "
                     "§3.2.2): a planar win is necessary, not sufficient, for 3D; compare a spatial "
                     "model (examples/monoped3d.yaml) for the full trade.")
    if audit_note:
        notes.append(audit_note)
    return notes


def _sweep_answer(c: Comparison) -> str:
    """Per-n ratios and verdicts of the sweep as a table."""
    if not c.sweep:
        return ""
    rows = []
    for row in c.sweep:
        a, r = row.stats["absolute"], row.stats["relative"]
        t = timing_answer(a, r)
        rows.append([row.n, t["median_solve_time_ratio"], t["median_time_per_iteration_ratio"],
                     t["median_iterations_ratio"], f"{a.successes}/{a.solves} vs "
                     f"{r.successes}/{r.solves}", t["verdict"]])
    return "\n".join(["Chain sweep, absolute / relative:", "",
                      md_table(["n", "median solve time", "per iteration", "iterations",
                                "converged", "verdict"], rows)])


def section_answer(c: Comparison) -> str:
    """The chapter's question and this run's answer, with its caveats."""
    rule = (f"Verdict rule: absolute wins (loses) when its median solve time is more than "
            f"{100 * TIE_BAND:.0f} % below (above) relative's and the interquartile ranges do "
            "not overlap; otherwise there is no clear winner.")
    lines = ["## 8. Answer", "", f"> {QUESTION}", "",
             f"For **{c.model.name}** on this machine: {answer_sentence(c)}", "", rule, ""]
    if c.sweep:
        lines += [_sweep_answer(c), ""]
    lines += [f"- {n}" for n in caveats(c)]
    return "\n".join(lines) + "\n"


def markdown(c: Comparison) -> str:
    """The whole report.md."""
    title = (f"# absgen compare: {c.model.name}\n\nAbsolute vs relative orientation coordinates "
             f"for `{c.model.source or c.model.name}` ({len(c.model.bodies)} bodies, "
             f"{c.model.n_joints} joints), collocation `{_scheme(c)}` ({c.sizes['absolute'].N} "
             "points). Every number is also in `summary.json`; the answer is in section 8.\n")
    sections = [title, section_counts(c), section_sparsity(c), section_sizes(c),
                section_formulations(c), section_timing(c),
                section_sweep(c), section_motion(c), section_run(c), section_answer(c)]
    return "\n".join(s for s in sections if s)


def _scheme(c: Comparison) -> str:
    """The run's collocation scheme (its options), else the model's."""
    return str(c.run.get("options", {}).get("collocation") or c.model.task.collocation)


def write_report(c: Comparison, folder: Path) -> list[Path]:
    """Write ``report.md`` and ``summary.json`` into ``folder``; return their paths."""
    md = folder / "report.md"
    md.write_text(markdown(c))
    return [md, write_summary(c, folder / "summary.json")]
