"""The default bound on every body's world roll (issue 19, item 1): in a spatial model each world
roll that is a variable of the NLP (every body's in absolute coordinates, the floating base's in
both) is bounded by ±``Body.roll_limit`` (default ``DEFAULT_ROLL_LIMIT``, 1.3 rad) as a plain
variable bound, overridable per body in the model file; the consistency check says when an
optimum rests on it. Expected values are counted by hand from the examples' joint trees."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import QResult

from absgen.analysis.consistency import consistency, roll_bound_warnings, rolls_on_bound
from absgen.model import ModelError, load_model, parse_model
from absgen.model.types import DEFAULT_ROLL_LIMIT
from absgen.nlp.kernels import kernel_functions
from absgen.nlp.layout import layout_of
from absgen.nlp.transcription import transcribe

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
MONOPED = (EXAMPLES / "monoped3d.yaml").read_text()


def _layout(problem) -> dict:
    return layout_of(problem, kernel_functions(problem))


def _q_bounds(problem) -> dict[str, tuple[float, float]]:
    """Finite bounds on q by coordinate name."""
    q = problem.node_block("q").slice
    names = problem.dynamics.coords.names
    return {n: (lo, hi) for n, lo, hi in zip(names, problem.lower[q], problem.upper[q])
            if math.isfinite(lo) or math.isfinite(hi)}


def test_every_world_roll_is_bounded_by_default() -> None:
    model = load_model(EXAMPLES / "monoped3d.yaml")
    assert all(b.roll_limit == DEFAULT_ROLL_LIMIT == 1.3 for b in model.bodies)
    absolute, relative = (_q_bounds(transcribe(model, f)) for f in ("absolute", "relative"))
    # absolute: trunk, thigh and shank each own a world roll; nothing else of q is bounded
    assert absolute == {"body.roll": (-1.3, 1.3), "thigh.roll": (-1.3, 1.3), "shank.roll": (-1.3, 1.3)}
    # relative: the floating base's roll, and the hip pitch and knee ranges of the file
    assert relative == {"base.roll": (-1.3, 1.3), "hip.pitch": (-math.pi / 2, math.pi / 2), "knee": (0.0, math.pi)}


def test_the_quadruped_bounds_its_twelve_bodies_and_keeps_its_hip_ranges() -> None:
    model = load_model(EXAMPLES / "quadruped3d.yaml")
    absolute = _q_bounds(transcribe(model, "absolute"))
    assert sorted(absolute) == sorted(f"{b.name}.roll" for b in model.bodies) and len(absolute) == 12
    relative = _q_bounds(transcribe(model, "relative"))
    assert relative["base.roll"] == (-1.3, 1.3)
    assert relative["hip_fl.roll"] == (-math.pi / 4, math.pi / 4)  # the file's range, not the default


def test_a_floating_base_range_on_roll_is_its_bound() -> None:
    # the sprint's base range bounds roll to ±0.5 in both formulations; the legs keep 1.3
    model = load_model(EXAMPLES / "monoped3d_sprint.yaml")
    absolute = _q_bounds(transcribe(model, "absolute"))
    assert absolute["body.roll"] == (-0.5, 0.5) and absolute["thigh.roll"] == (-1.3, 1.3)
    assert _q_bounds(transcribe(model, "relative"))["base.roll"] == (-0.5, 0.5)


def test_roll_limit_per_body_in_the_model_file() -> None:
    text = MONOPED.replace("thigh: {mass: 0.6, length: 0.25, radius: 0.01}",
                           "thigh: {mass: 0.6, length: 0.25, radius: 0.01, roll_limit: 0.9}")
    text = text.replace("shank: {mass: 0.4, length: 0.25, radius: 0.01}",
                        "shank: {mass: 0.4, length: 0.25, radius: 0.01, roll_limit: null}")
    model = parse_model(text)
    assert [b.roll_limit for b in model.bodies] == [1.3, 0.9, None]
    assert _q_bounds(transcribe(model, "absolute")) == {"body.roll": (-1.3, 1.3), "thigh.roll": (-0.9, 0.9)}
    # the layout (hence the C's NODE_LOWER / NODE_UPPER) carries them once per node
    layout = _layout(transcribe(model, "absolute"))
    q = next(b for b in layout["node"] if b["name"] == "q")
    names = layout["coordinates"]
    assert layout["bounds"]["upper"][q["offset"] + names.index("thigh.roll")] == 0.9
    assert layout["bounds"]["upper"][q["offset"] + names.index("shank.roll")] is None


@pytest.mark.parametrize(("value", "message"), [
    ("0", "bodies.thigh.roll_limit: expected a number > 0"),
    ("-1", "bodies.thigh.roll_limit: expected a number > 0"),
    ("wide", "bodies.thigh.roll_limit"),
])
def test_a_bad_roll_limit_names_its_line(value: str, message: str) -> None:
    text = MONOPED.replace("thigh: {mass: 0.6, length: 0.25, radius: 0.01}",
                           f"thigh: {{mass: 0.6, length: 0.25, radius: 0.01, roll_limit: {value}}}")
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "roll_limit:" in t and "thigh" in t)
    with pytest.raises(ModelError) as info:
        parse_model(text, "m.yaml")
    assert any(str(p).startswith(f"m.yaml:{line}: {message}") for p in info.value.problems), str(info.value)


def test_a_roll_limit_on_a_floating_base_with_a_roll_range_is_refused() -> None:
    text = (EXAMPLES / "monoped3d_sprint.yaml").read_text()
    text = text.replace("body: {mass: 5.0, length: 0.4, tip: [0.2, 0, 0], com: [0, 0, 0], radius: 0.05}",
                        "body: {mass: 5.0, length: 0.4, tip: [0.2, 0, 0], com: [0, 0, 0], radius: 0.05, roll_limit: 1}")
    assert "roll_limit: 1}" in text
    with pytest.raises(ModelError, match=r"bodies\.body\.roll_limit: body 'body' is the floating base, whose "
                                         r"joint 'base' already bounds its roll"):
        parse_model(text, "s.yaml")


def test_a_planar_body_has_no_roll_limit() -> None:
    text = (EXAMPLES / "pendulum2.yaml").read_text().replace("    length: 0.5            # com and",
                                                            "    roll_limit: 1.0\n    length: 0.5            # com and")
    with pytest.raises(ModelError, match=r"bodies\.lower\.roll_limit: .*only in a 3D model"):
        parse_model(text)


def test_the_consistency_check_names_a_roll_resting_on_its_bound() -> None:
    layout = _layout(transcribe(load_model(EXAMPLES / "monoped3d.yaml"), "absolute"))
    names = layout["coordinates"]
    q = np.zeros((layout["N"], layout["nq"]))
    assert rolls_on_bound(QResult(layout, q)) == []
    q[7:10, names.index("thigh.roll")] = -1.3 + 1e-9   # on the bound, inside Ipopt's relaxation
    q[12, names.index("shank.roll")] = 1.299            # near it, not on it
    found = rolls_on_bound(QResult(layout, q))
    assert [(owner, list(nodes)) for owner, nodes, _ in found] == [("thigh", [7, 8, 9])]
    (line,) = roll_bound_warnings(QResult(layout, q))
    assert line.startswith("thigh: roll -1.3000 rad rests on its bound at 3 node(s), first node 7")
    assert "roll_limit" in line


def test_the_consistency_report_counts_rolls_on_bound() -> None:
    # consistency() needs the rows of g too: an all-zero solution of the layout's sizes
    layout = _layout(transcribe(load_model(EXAMPLES / "monoped3d.yaml"), "relative"))
    names = layout["coordinates"]
    nodes = np.zeros((layout["N"], layout["nz"]))
    q = next(b for b in layout["node"] if b["name"] == "q")
    nodes[3:5, q["offset"] + names.index("base.roll")] = 1.3
    blocks = {b["name"]: b for b in layout["node"]}

    class Res(QResult):
        g = np.zeros(layout["n_g"])
        constr_viol = 0.0

        def __getitem__(self, name: str) -> np.ndarray:
            b = blocks[name]
            return nodes[:, b["offset"]:b["offset"] + b["size"]]

        def param(self, name: str) -> np.ndarray:
            return np.array(next(p["default"] for p in layout["params"] if p["name"] == name))

    report = consistency(Res(layout, nodes))
    assert report["rolls_on_bound"] == 2.0 and report["min_abs_cos_roll"] == pytest.approx(math.cos(1.3))


def _block(problem, name: str):
    return next((c for c in problem.constraints if c.name == name), None)


def _sin_rows(problem) -> dict[str, tuple[float, float]]:
    """The final_bounds rows on a body's sine of world roll: name → (lower, upper)."""
    block = _block(problem, "final_bounds")
    return {n: (lo, hi) for n, lo, hi in zip(block.row_names, block.lower, block.upper) if ".sin_" in n}


def test_relative_coordinates_bound_the_final_roll_of_a_body_whose_world_pitch_is_bounded() -> None:
    # the drop test bounds the thigh's and shank's world pitch at the last node; in relative
    # coordinates those are atan2 expressions that jump by π where the roll passes ±π/2, so the
    # same node bounds their sine of roll by ±sin(roll_limit); absolute ones are variables
    monoped = load_model(EXAMPLES / "monoped3d.yaml")
    assert _sin_rows(transcribe(monoped, "absolute")) == {}
    relative = transcribe(monoped, "relative")
    assert _block(relative, "final_bounds").row_names == (
        "q.base.z", "thigh.pitch", "shank.pitch", "thigh.sin_roll", "shank.sin_roll")
    s = math.sin(1.3)
    assert _sin_rows(relative) == {"thigh.sin_roll": (-s, s), "shank.sin_roll": (-s, s)}
    # the quadruped: its eight leg bodies with a final pitch bound, not the trunk or tail
    quadruped = load_model(EXAMPLES / "quadruped3d.yaml")
    bounded = sorted(f"{body}.sin_roll" for body, *_ in quadruped.task.final_body_bounds)
    assert sorted(_sin_rows(transcribe(quadruped, "relative"))) == bounded and len(bounded) == 8
    # no final body bounds, no rows (the sprints, the ball pendulum)
    for name in ("monoped3d_sprint", "quadruped3d_sprint", "pendulum_ball3d"):
        problem = transcribe(load_model(EXAMPLES / f"{name}.yaml"), "relative")
        assert _block(problem, "final_bounds") is None or _sin_rows(problem) == {}, name
    # roll_limit per body: 0.9 on the thigh, null on the shank (no row)
    text = MONOPED.replace("thigh: {mass: 0.6, length: 0.25, radius: 0.01}",
                           "thigh: {mass: 0.6, length: 0.25, radius: 0.01, roll_limit: 0.9}")
    text = text.replace("shank: {mass: 0.4, length: 0.25, radius: 0.01}",
                        "shank: {mass: 0.4, length: 0.25, radius: 0.01, roll_limit: null}")
    assert _sin_rows(transcribe(parse_model(text), "relative")) == {
        "thigh.sin_roll": (-math.sin(0.9), math.sin(0.9))}


def test_a_final_roll_row_is_the_sine_of_pinocchios_world_roll() -> None:
    # the oracle: Pinocchio's placement of each body, its ZXY roll asin(R21) (R = Rz Rx Ry)
    pin = pytest.importorskip("pinocchio")
    from pinocchio_models import pinocchio_model
    model = load_model(EXAMPLES / "quadruped3d.yaml")
    problem = transcribe(model, "relative")
    block = _block(problem, "final_bounds")
    built = pinocchio_model(model)
    data = built.model.createData()
    parent = {j.child: j for j in model.joints}
    rng = np.random.default_rng(3)
    for _ in range(3):
        joints = rng.normal(0.0, 0.6, model.n_coordinates)
        z = np.zeros(problem.nz)
        z[problem.node_block("q").slice] = joints
        rows = np.array(block.kernel(z, problem.param_defaults())).ravel()
        qp = np.zeros(built.model.nq)
        qp[built.index] = joints
        pin.forwardKinematics(built.model, data, qp)
        checked = 0
        for name, value in zip(block.row_names, rows):
            if ".sin_" in name:
                R = data.oMi[built.model.getJointId(parent[name.removesuffix(".sin_roll")].name)].rotation
                assert value == pytest.approx(R[2, 1], abs=1e-12), name
                checked += 1
        assert checked == 8


def test_the_consistency_check_names_a_final_roll_row_on_its_bound() -> None:
    layout = _layout(transcribe(load_model(EXAMPLES / "monoped3d.yaml"), "relative"))
    block = next(c for c in layout["constraints"] if c["name"] == "final_bounds")
    g = np.zeros(layout["n_g"])
    g[block["offset"] + block["row_names"].index("thigh.sin_roll")] = -math.sin(1.3)   # on the bound
    g[block["offset"] + block["row_names"].index("shank.sin_roll")] = math.sin(1.2)    # inside it

    class Res(QResult):
        pass

    res = Res(layout, np.zeros((layout["N"], layout["nq"])))
    res.g = g
    ((owner, nodes, roll),) = rolls_on_bound(res)
    assert (owner, list(nodes), roll) == ("thigh", [layout["N"] - 1], pytest.approx(-1.3))
    (line,) = roll_bound_warnings(res)
    assert line.startswith("thigh: roll -1.3000 rad rests on its bound at 1 node(s), first node 29")
