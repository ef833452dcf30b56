"""``absgen compare`` and its measurements, against oracles that do not share its code.

- Coriolis Hessian patterns of a 4-link chain: the structure the seed chapter describes (§3.2.1,
  fig. 3.2), asserted as measured, and the pattern computed from the symbolic (AD) Hessian
  against central finite differences of the evaluated C q̇ (no derivatives at all);
- operation counting on expressions whose count is known by hand;
- summary numbers against the Problem objects and their layout;
- figures are real, non-blank PNGs;
- the command end to end on the 2-link chain, its --help, its usage errors, and that a failing
  run leaves the previous report untouched.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner
from rich.progress import Progress

from absgen.analysis import canvas, comparison, counts, figures, markdown, report, sparsity, summary, timing
from absgen.cli import compare as command
from absgen.cli.main import main
from absgen.codegen.generate import kernel_functions
from absgen.physics.dynamics import Dynamics, derive
from absgen.nlp.layout import layout_of
from absgen.model import chain_model, chain_yaml, load_model
from absgen.nlp.transcription import transcribe
from conftest import EXAMPLES, chain

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# ------------------------------------------------------------------ finite-difference oracle


def fd_hessian_patterns(dyn: Dynamics, points: int = 3, h: float = 1e-2,
                        threshold: float = 1e-6) -> np.ndarray:
    """(nq, 2nq, 2nq) bool: entries of ∇²(C q̇)_i that central second differences of the
    evaluated C q̇ find non-zero at any of ``points`` random states.

    An identically-zero entry gives a quotient of pure rounding (~1e-12 here), far below the
    threshold; a true non-zero is O(0.01 … 1) at random states.
    """
    f = dyn.functions()["coriolis"]
    n = 2 * dyn.nq
    pairs = [(j, k) for j in range(n) for k in range(j, n)]
    signs = ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1))  # (sj, sk, weight)
    batch = f.map(len(pairs) * len(signs))
    rng = np.random.default_rng(7)
    found = np.zeros((dyn.nq, n, n), dtype=bool)
    for _ in range(points):
        z0 = rng.uniform(-2.0, 2.0, n)
        Z = np.repeat(z0[:, None], len(pairs) * len(signs), axis=1)
        for p, (j, k) in enumerate(pairs):
            for s, (sj, sk, _) in enumerate(signs):
                Z[j, p * len(signs) + s] += sj * h
                Z[k, p * len(signs) + s] += sk * h
        values = np.array(batch(Z[:dyn.nq], Z[dyn.nq:]).full()).reshape(dyn.nq, len(pairs), len(signs))
        H = values @ np.array([w for *_, w in signs]) / (4 * h * h)
        for p, (j, k) in enumerate(pairs):
            found[:, j, k] |= np.abs(H[:, p]) > threshold
            found[:, k, j] |= np.abs(H[:, p]) > threshold
    return found


def fd_dependencies(dyn: Dynamics, points: int = 3, h: float = 1e-3) -> np.ndarray:
    """(nq, 2nq) bool: variables each (C q̇)_i changes with, by central first differences."""
    f = dyn.functions()["coriolis"]
    n = 2 * dyn.nq
    rng = np.random.default_rng(8)
    found = np.zeros((dyn.nq, n), dtype=bool)
    for _ in range(points):
        z0 = rng.uniform(-2.0, 2.0, n)
        for j in range(n):
            zp, zm = z0.copy(), z0.copy()
            zp[j] += h
            zm[j] -= h
            d = (np.array(f(zp[:dyn.nq], zp[dyn.nq:])) - np.array(f(zm[:dyn.nq], zm[dyn.nq:]))) / (2 * h)
            found[:, j] |= np.abs(d.ravel()) > 1e-6
    return found


@pytest.fixture(scope="module")
def chain4() -> dict[str, tuple[Dynamics, list[sparsity.HessianPattern]]]:
    """formulation → (dynamics, Coriolis Hessian patterns) of the 4-link chain."""
    out = {}
    for form in ("absolute", "relative"):
        dyn = derive(chain_model(4), form)
        out[form] = dyn, sparsity.coriolis_hessians(dyn)
    return out


# ------------------------------------------------------------------ Coriolis Hessian structure


def test_absolute_coriolis_hessians_have_fewer_nonzeros_for_every_link(chain4) -> None:
    """Fig. 3.2's claim, as measured: fewer non-zeros in every link's Hessian (25 each in
    absolute; 48, 40, 34, 30 in relative), so fewer per Hessian row on average too."""
    absolute = [p.nnz_numeric for p in chain4["absolute"][1]]
    relative = [p.nnz_numeric for p in chain4["relative"][1]]
    assert absolute == [25, 25, 25, 25]
    assert relative == [48, 40, 34, 30]
    for a, r in zip(chain4["absolute"][1], chain4["relative"][1]):
        assert a.nnz_numeric < r.nnz_numeric
        assert a.mean_row_nnz < r.mean_row_nnz


def test_coriolis_terms_depend_on_about_as_many_coordinates(chain4) -> None:
    """Which of the 8 variables (q, q̇) each (C q̇)_i depends on, as found — NOT fewer in absolute:
    7 for every link (all q, every q̇ except its own); relative 7, 7, 7 and 6 (never q1, by the
    chain's rotational symmetry; link 4 also not q̇4). For link 4 absolute depends on one more."""
    absolute = [p.n_dependencies for p in chain4["absolute"][1]]
    relative = [p.n_dependencies for p in chain4["relative"][1]]
    assert absolute == [7, 7, 7, 7]
    assert relative == [7, 7, 7, 6]
    for i, p in enumerate(chain4["absolute"][1]):
        assert not p.depends_on[4 + i]  # (C q̇)_i has no q̇_i² term: sin(q_i − q_i) = 0
    assert not any(p.depends_on[0] for p in chain4["relative"][1])


def test_absolute_angle_pairs_couple_only_through_own_link(chain4) -> None:
    """The chapter's reason: each world angle enters alone, so in ∇²(C q̇)_i no two other angles
    q_j, q_k (j ≠ k, both ≠ i) couple — (C q̇)_i = Σ_j c_ij sin(q_i − q_j) q̇_j²."""
    for i, p in enumerate(chain4["absolute"][1]):
        qq = p.numeric[:4, :4]
        others = [j for j in range(4) if j != i]
        assert not any(qq[j, k] for j in others for k in others if j != k), i
        assert all(qq[i, j] for j in others)


def test_numeric_patterns_equal_finite_differences(chain4) -> None:
    """Patterns from the symbolic Hessian (evaluated) equal central finite differences of C q̇,
    per link and entry, and so do the dependencies; CasADi's structural pattern contains them
    (it may hold extra, identically zero entries, which is why both are reported)."""
    for form, (dyn, patterns) in chain4.items():
        fd = fd_hessian_patterns(dyn)
        deps = fd_dependencies(dyn)
        for i, p in enumerate(patterns):
            assert np.array_equal(p.numeric, fd[i]), (form, i)
            assert np.array_equal(p.depends_on, deps[i]), (form, i)
            assert not (fd[i] & ~p.structural).any(), (form, i)


# ------------------------------------------------------------------ operation counts


def test_operation_count_follows_its_definition() -> None:
    """Counted with CSE, without inputs, outputs and constants: sin(x)·y + sin(x)·y built from
    two separate products is sin, mul, twice = 3; a constant matrix is 0."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    assert counts.count_expression("e", [x, y], ca.sin(x) * y + ca.sin(x) * y)[0] == 3
    assert counts.count_expression("e", [x, y], x * y + ca.sin(x) + 2.0)[0] == 4
    assert counts.count_expression("c", [x], ca.SX(ca.DM([[1, 2], [3, 4]])))[0] == 0
    without_cse = counts.count_function(ca.Function("e", [x, y], [ca.sin(x) * y + ca.sin(x) * y]))
    assert without_cse[0] == 5


def test_planar_terms_without_expressions_are_not_applicable(chain4) -> None:
    """φ and J_c are empty for planar models (n/a, not 0); C q̇ is cheaper in absolute."""
    by_key = {f: {c.key: c for c in counts.term_counts(dyn)} for f, (dyn, _) in chain4.items()}
    for form in by_key:
        assert by_key[form]["phi"].operations is None and "n/a" in by_key[form]["phi"].note
        assert by_key[form]["Jc"].operations is None
    assert by_key["absolute"]["Cv"].operations < by_key["relative"]["Cv"].operations


# ------------------------------------------------------------------ summary against Problem


def _symbolic(model: Any, nodes: int) -> comparison.Comparison:
    options = command._run_options(2, 1, nodes, None, 8, None, True)
    with Progress(disable=True) as bar:
        return command.measure_symbolic(model, options, bar)


@pytest.mark.parametrize("model", [chain(4), load_model(EXAMPLES / "pendulum2.yaml")],
                         ids=["chain4", "pendulum2"])
def test_summary_sizes_equal_problem_and_layout(model: Any) -> None:
    """n_x, n_g, nnz_jac, nnz_hess and every block of summary.json are the Problem's own."""
    data = summary.summary(_symbolic(model, 12))
    for form in ("absolute", "relative"):
        problem = transcribe(model, form, 12)
        layout = layout_of(problem, kernel_functions(problem))
        got = data["sizes"][form]
        assert (got["variables"], got["constraints"]) == (problem.n_x, problem.n_g)
        assert (got["nnz_jac"], got["nnz_hess"]) == (layout["nnz_jac"], layout["nnz_hess"])
        assert [(b["name"], b["count"], b["rows"], b["jac"], b["hess"])
                for b in got["blocks"] if b["kind"] == "constraint"] == \
            [(c["name"], c["count"], c["rows"], c["jac"], c["hess"]) for c in layout["constraints"]]
    a, r = data["sizes"]["absolute"], data["sizes"]["relative"]
    assert data["answer"]["n_x_ratio"] == a["variables"] / r["variables"]


def test_symbolic_measurements_build_each_formulations_kernels_once(monkeypatch) -> None:
    """The kernel counts and the problem sizes share one ``kernel_functions`` per formulation
    (the costly symbolic step of ``absgen compare`` before any build), and still agree with a
    fresh build of their own."""
    from absgen.analysis import sizes
    from absgen.nlp import kernels

    built: list[str] = []

    def counted(problem: Any) -> Any:
        built.append(problem.formulation)
        return kernel_functions(problem)

    for module in (kernels, counts, sizes):
        monkeypatch.setattr(module, "kernel_functions", counted)
    model = chain(3)
    comparison = _symbolic(model, 6)
    assert sorted(built) == ["absolute", "relative"]
    for form in ("absolute", "relative"):
        problem = transcribe(model, form, 6)
        assert comparison.kernels[form] == counts.kernel_counts(problem)
        assert comparison.sizes[form] == sizes.problem_size(problem)


# ------------------------------------------------------------------ figures


def assert_png(path: Path) -> None:
    """A PNG by signature, of plausible size, and not blank (more than a few colours)."""
    from PIL import Image

    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    assert len(data) > 2000, path
    with Image.open(path) as image:
        assert image.width > 100 and image.height > 100
        assert len(np.unique(np.asarray(image.convert("L")))) > 8, f"{path} looks blank"


def _fake_timing() -> tuple[dict[str, timing.TimingStats], list[timing.SolveRecord]]:
    rng = np.random.default_rng(0)
    records = [timing.SolveRecord(f"x_{f}", f, s, "Solve_Succeeded", True,
                                  int(rng.integers(20, 90)), 1.0, float(rng.uniform(0.1, 0.3)), 0.05)
               for s in range(5) for f in ("absolute", "relative")]
    return {f: timing.summarise(records, f) for f in ("absolute", "relative")}, records


@pytest.mark.slow
def test_figures_are_written_as_valid_pngs(tmp_path: Path) -> None:
    c = _symbolic(chain(3), 10)
    stats, records = _fake_timing()
    row = comparison.SweepRow(n=3, cv_ops={}, hess_ops={}, n_x={}, nnz_hess={}, coriolis_nnz={},
                          stats=stats)
    paths = [
        figures.operation_counts(c.terms, c.kernels, tmp_path / "ops.png"),
        figures.coriolis_spy(c.hessians, c.variables, tmp_path / "spy.png"),
        figures.problem_sizes(c.sizes, tmp_path / "sizes.png"),
        figures.solve_times(stats, records, tmp_path / "times.png"),
        figures.sweep_times([row, comparison.SweepRow(**{**row.__dict__, "n": 4})], tmp_path / "sweep.png"),
    ]
    for path in paths:
        assert_png(path)


# ------------------------------------------------------------------ the command


def test_help_teaches() -> None:
    result = CliRunner().invoke(main, ["compare", "--help"])
    assert result.exit_code == 0
    for word in ("--seeds", "--jobs", "--sweep", "--skip-solve", "report.md", "summary.json"):
        assert word in result.output


def test_sweep_with_skip_solve_is_a_usage_error(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["compare", str(EXAMPLES / "pendulum2.yaml"), "--out",
                                       str(tmp_path / "r"), "--sweep", "chain", "--skip-solve"])
    assert result.exit_code == 1
    assert not (tmp_path / "r").exists()


def test_failed_run_leaves_previous_report_untouched(tmp_path: Path, monkeypatch) -> None:
    out = tmp_path / "rep"
    args = ["compare", str(EXAMPLES / "pendulum2.yaml"), "--out", str(out), "--skip-solve",
            "--nodes", "8"]
    assert CliRunner().invoke(main, args).exit_code == 0
    before = (out / "summary.json").read_bytes()

    def broken(*_: Any) -> None:
        raise RuntimeError("figure failed")

    monkeypatch.setattr(command, "draw_figures", broken)
    result = CliRunner().invoke(main, args)
    assert result.exit_code != 0
    assert (out / "summary.json").read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]  # no staging folder left behind


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_compare_writes_report_for_two_link_chain(tmp_path: Path) -> None:
    """End to end: builds, 2 seeds × 2 solves, motion, figures, report.md and summary.json."""
    model = tmp_path / "pendulum2.yaml"
    model.write_text(chain_yaml(2, torque_limit=25.0, nodes=20))
    out = tmp_path / "reports" / "p2"
    result = CliRunner().invoke(main, ["compare", str(model), "--out", str(out), "--seeds", "2",
                                       "--jobs", "1"])
    assert result.exit_code == 0, result.output
    data = json.loads((out / "summary.json").read_text())
    assert len(data["timing"]["records"]) == 4
    assert {r["audit"]["verdict"] for r in data["timing"]["records"]} <= {"PASS", "FAIL"}
    assert {m["audit"]["verdict"] for m in data["motion"].values()} <= {"PASS", "FAIL"}
    assert data["answer"]["verdict"] != "not measured"
    assert data["versions"]["ipopt"] != "unknown"
    text = (out / "report.md").read_text()
    assert "## 8. Answer" in text and data["answer"]["verdict"] in text
    assert "### The physics audit of every solve" in text and "audit of the converged solves" in result.output
    # piped (CliRunner is no terminal): every solve named as it starts and ends
    lines = result.output.splitlines()
    for index, (formulation, seed) in enumerate([("absolute", 0), ("relative", 0), ("absolute", 1),
                                                 ("relative", 1)]):
        label = f"solve {index + 1} of 4 ({formulation}, seed {seed}): "
        assert label + "started" in lines, result.output
        assert any(line.startswith(label) and " iterations, objective " in line for line in lines)
    assert any(line.startswith("motion (relative, straight-line start): ") for line in lines)
    for key, rel in data["figures"].items():
        assert rel in text, key
        if rel.endswith(".png"):
            assert_png(out / rel)
    assert (out / "figures" / "motion.gif").read_bytes()[:6] == b"GIF89a"
    assert sorted(p.name for p in (out / "build").iterdir()) == ["pendulum2_absolute",
                                                                 "pendulum2_relative"]
    assert [p.name for p in out.parent.iterdir()] == ["p2"]


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_parallel_solves_equal_serial_solves(built) -> None:
    """Two worker processes, each with its own handles, give the serial results in task order."""
    folders = {f: built(2, f).path for f in ("absolute", "relative")}
    tasks = timing.solve_tasks(folders, [0, 1], timing.ipopt_options())
    serial = timing.run_solves(tasks, 1)
    parallel = timing.run_solves(tasks, 2)
    key = [(r.formulation, r.seed, r.status_name, r.iterations, round(r.objective, 9)) for r in serial]
    assert key == [(r.formulation, r.seed, r.status_name, r.iterations, round(r.objective, 9))
                   for r in parallel]


def test_contact_patterns_of_a_hopper_when_the_model_has_contacts() -> None:
    """Seed fig. 3.3 for a planar hopper (floating base, hip, knee, one foot contact): J_L and
    the Hessian of the foot height are no denser in absolute coordinates; a chain has none."""
    path = EXAMPLES / "hop2d.yaml"
    if not path.exists():
        pytest.skip("no contact model in examples/")
    model = load_model(path)
    found = {f: sparsity.contact_patterns(derive(model, f)) for f in ("absolute", "relative")}
    assert [p.name for p in found["absolute"]] == [c.name for c in model.contacts]
    for a, r in zip(found["absolute"], found["relative"]):
        assert a.jacobian.nnz_numeric <= r.jacobian.nnz_numeric
        assert a.height_hessian.nnz_numeric < r.height_hessian.nnz_numeric
        assert not (a.height_hessian.numeric & ~a.height_hessian.structural).any()
    assert sparsity.contact_patterns(derive(chain_model(2), "absolute")) == []


def test_refuses_to_replace_a_folder_that_is_not_a_report(tmp_path: Path) -> None:
    """--out is replaced as a whole, so a folder with other content is never taken."""
    (tmp_path / "precious.txt").write_text("keep me")
    result = CliRunner().invoke(main, ["compare", str(EXAMPLES / "pendulum2.yaml"), "--out",
                                       str(tmp_path), "--skip-solve"])
    assert result.exit_code == 1
    assert (tmp_path / "precious.txt").read_text() == "keep me"


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_sweep_rows_report_each_n(built, tmp_path: Path) -> None:
    """A one-member sweep from the session's 2-link builds: stats, counts and sizes per n."""
    models = [(2, chain(2))]
    folders = {2: {f: built(2, f).path for f in ("absolute", "relative")}}
    points, records = timing.run_sweep(models, folders, [0, 1], 1, timing.ipopt_options(),
                                       lambda _: None)
    assert len(records) == 4 and [p.n for p in points] == [2]
    row = command.sweep_row(points[0], None)
    for form in ("absolute", "relative"):
        assert row.n_x[form] == transcribe(chain(2), form).n_x
        assert row.stats[form].solves == 2
    assert row.cv_ops["absolute"] < row.cv_ops["relative"]
    assert_png(figures.sweep_times([row], tmp_path / "sweep.png"))


# ------------------------------------------------------------------ readable figures and report

def _captured_figure(monkeypatch, draw) -> Any:
    """Run a figure function with ``figures.save`` capturing the Figure it would write."""
    captured = {}

    def keep(fig, path, dpi=canvas.DPI):
        captured["fig"] = fig
        return path

    monkeypatch.setattr(figures, "save", keep)
    draw()
    return captured["fig"]


def test_coriolis_spy_explains_its_colours_and_names_floating_coordinates(monkeypatch) -> None:
    model = load_model(EXAMPLES / "monoped2d.yaml")
    dyn = {f: derive(model, f) for f in ("absolute", "relative")}
    hessians = {f: sparsity.coriolis_hessians(d) for f, d in dyn.items()}
    names = {f: list(d.coords.names) for f, d in dyn.items()}
    fig = _captured_figure(monkeypatch, lambda: figures.coriolis_spy(
        hessians, sparsity.variable_names(dyn["absolute"]), Path("x.png"), names))
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["numerically non-zero", "structural only (identically zero)", "zero"]
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("absolute, q1 = base.x:")
    assert any(t.startswith("relative, q3 = base.pitch:") for t in titles)
    assert not any("link" in t for t in titles)  # base.x is not a link


def test_contact_spy_has_tick_labels_and_spelled_out_formulations(monkeypatch) -> None:
    model = load_model(EXAMPLES / "monoped2d.yaml")
    dyn = {f: derive(model, f) for f in ("absolute", "relative")}
    patterns = {f: sparsity.contact_patterns(d) for f, d in dyn.items()}
    names = {f: list(d.coords.names) for f, d in dyn.items()}
    fig = _captured_figure(monkeypatch, lambda: figures.contact_spy(patterns, Path("x.png"), names))
    jac = fig.axes[0]
    assert [t.get_text() for t in jac.get_yticklabels()] == ["$x_c$", "$z_c$"]
    assert len(jac.get_xticklabels()) == dyn["absolute"].nq
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("foot, absolute: J_L") and titles[1].startswith("foot, relative: J_L")
    assert not any(" A " in t or " R " in t for t in titles)
    assert "base.pitch" in fig._suptitle.get_text() and fig.legends


def test_report_numbers_are_rounded_to_what_they_mean() -> None:
    assert [markdown.sig(v) for v in (155.4, 89.14, 0.9266, 1234.5, 1.0, 0.0)] == \
        ["155", "89.1", "0.927", "1234", "1", "0"]
    assert markdown.sig(3.14159, 4) == "3.142"


def test_operation_difference_column_says_fewer_or_more() -> None:
    fewer = report._reduction_cell(counts.OpCount("Cv", "", 28), counts.OpCount("Cv", "", 34))
    more = report._reduction_cell(counts.OpCount("Cv", "", 40), counts.OpCount("Cv", "", 32))
    assert fewer == "17.6 % fewer" and more == "25.0 % more"


def test_compare_prints_the_answer_on_the_terminal(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["compare", str(EXAMPLES / "pendulum2.yaml"), "--out",
                                       str(tmp_path / "r"), "--skip-solve", "--nodes", "8"])
    assert result.exit_code == 0, result.output
    data = json.loads((tmp_path / "r" / "summary.json").read_text())
    line = next(line for line in result.output.splitlines() if line.startswith("pendulum2: absolute:"))
    assert line.endswith(f"→ {data['answer']['verdict']}.")
