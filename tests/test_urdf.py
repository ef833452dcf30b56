"""URDF model files (absgen.model.urdf, robot_file) and `absgen urdf`: what is read, refused and
overridden, written out here as small URDFs; the dynamics of what is read against Pinocchio's
model of the same file (arbitrary axes, prismatic and continuous joints, rotated inertial frames,
fixed joints with rpy, a floating and a welded root)."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner
from urdf_robots import model_text, robot_path

from absgen.cli import main
from absgen.codegen.generate import generated_files
from absgen.model import ModelError, load_model, parse_model
from absgen.model.urdf import MIN_LINK_LENGTH, absgen_name
from absgen.nlp.transcription import transcribe
from absgen.physics.dynamics import derive

pytest.importorskip("yourdfpy")
pin = pytest.importorskip("pinocchio")

LINK = """  <link name="{name}">
    <inertial><origin xyz="{com}" rpy="{rpy}"/><mass value="{mass}"/>
      <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.003" izz="0.025"/></inertial>
  </link>
"""
ROBOT = """<?xml version="1.0"?>
<robot name="odd-bot">
""" + LINK.format(name="trunk", com="0.01 -0.02 0.03", rpy="0.1 0.2 0.3", mass="3.0") + \
    LINK.format(name="arm", com="0.0 0.0 -0.1", rpy="0.4 -0.2 0.1", mass="1.0") + \
    LINK.format(name="slider", com="0.05 0.0 0.0", rpy="0 0 0.5", mass="0.5") + \
    LINK.format(name="tool", com="0.02 0.01 0.0", rpy="0.3 0.3 0.3", mass="0.2") + \
    LINK.format(name="wheel", com="0 0 0", rpy="0 0 0", mass="0.3") + """  <link name="tip"/>
  <joint name="shoulder" type="revolute">
    <origin xyz="0.1 0.05 -0.02" rpy="0.2 -0.1 0.3"/><parent link="trunk"/><child link="arm"/>
    <axis xyz="0.3 0.5 -0.8"/><limit lower="-1.0" upper="1.5" effort="12" velocity="8"/>
  </joint>
  <joint name="slide" type="prismatic">
    <origin xyz="0 0 -0.2" rpy="0 0.3 0"/><parent link="arm"/><child link="slider"/>
    <axis xyz="0 0 1"/><limit lower="-0.1" upper="0.1" effort="50" velocity="1"/>
  </joint>
  <joint name="weld" type="fixed">
    <origin xyz="0.1 0 0" rpy="0.5 0.1 -0.2"/><parent link="slider"/><child link="tool"/>
  </joint>
  <joint name="spin" type="continuous">
    <origin xyz="0.05 0.02 0" rpy="0 0 0"/><parent link="tool"/><child link="wheel"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <origin xyz="0 0.03 -0.04" rpy="0 0 0"/><parent link="wheel"/><child link="tip"/>
  </joint>
</robot>
"""
TASK = """task:
  nodes: 5
  time_step: 0.05
  initial: {q: free, v: rest}
  final: {q: free, v: free}
"""


def _write(tmp_path, urdf: str = ROBOT, yaml: str = "", floating: bool = True, name: str = "odd.urdf"):
    (tmp_path / name).write_text(urdf)
    text = (f"name: odd\nformulation: relative\nrobot: {{urdf: {name}, floating_base: {str(floating).lower()}}}\n"
            + yaml + TASK)
    path = tmp_path / "odd.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("floating", [True, False])
def test_a_hand_written_urdf_has_pinocchios_dynamics(tmp_path, floating: bool) -> None:
    model = load_model(_write(tmp_path, yaml="contacts:\n  t: {link: tip, point: [0.01, 0, -0.02]}\n",
                              floating=floating))
    assert [b.name for b in model.bodies] == ["trunk", "arm", "slider", "wheel"][0 if floating else 1:]
    pm = pin.buildModelFromUrdf(str(tmp_path / "odd.urdf"), *([pin.JointModelFreeFlyer()] if floating else []))
    data = pm.createData()
    tip = pm.getFrameId("tip", pin.FrameType.BODY)
    pm.addFrame(pin.Frame("contact", pm.frames[tip].parentJoint, tip,
                          pm.frames[tip].placement * pin.SE3(np.eye(3), np.array([0.01, 0, -0.02])),
                          pin.FrameType.OP_FRAME))
    data = pm.createData()
    dyn = derive(model, "relative")
    f = dyn.functions()
    contact = ca.Function("c", [dyn.q], [dyn.contact_position])
    rng = np.random.default_rng(1)
    names = [j.name for j in model.joints if not j.kind.is_floating]
    for _ in range(10):
        q = rng.uniform(-1, 1, model.n_coordinates)
        q_pin = pin.neutral(pm)
        base = 6 if floating else 0
        if floating:
            from absgen.physics import rotations
            q[4] = 0.5
            q_pin[:3] = q[:3]
            q_pin[3:7] = pin.Quaternion(rotations.rotation_matrix(rotations.SPATIAL, q[3:6])).coeffs()
        for k, name in enumerate(names):
            joint = pm.joints[pm.getJointId(name)]
            value = q[base + k]
            q_pin[joint.idx_q:joint.idx_q + joint.nq] = [np.cos(value), np.sin(value)] if joint.nq == 2 else [value]
        pin.framesForwardKinematics(pm, data, q_pin)
        np.testing.assert_allclose(np.array(contact(q)).ravel(), data.oMf[-1].translation, atol=1e-12)
        if not floating:  # joint spaces agree one to one: compare M and gravity directly
            order = [pm.joints[pm.getJointId(n)].idx_v for n in names]
            M = pin.crba(pm, data, q_pin)
            M = np.triu(M) + np.triu(M, 1).T
            np.testing.assert_allclose(np.array(f["mass_matrix"](q)), M[np.ix_(order, order)], atol=1e-12)
            g = pin.computeGeneralizedGravity(pm, data, q_pin)
            np.testing.assert_allclose(np.array(f["gravity"](q)).ravel(), g[order], atol=1e-12)


def test_limits_and_names_are_read(tmp_path) -> None:
    model = load_model(_write(tmp_path))
    shoulder, slide, spin = (model.joints[model.coordinate_slice(n).start - 5] for n in ("shoulder", "slide", "spin"))
    assert shoulder.range == (-1.0, 1.5) and shoulder.torque_limit == 12 and shoulder.max_speed == 8
    assert np.allclose(shoulder.axes[0], np.array([0.3, 0.5, -0.8]) / np.linalg.norm([0.3, 0.5, -0.8]))
    assert slide.type == "prismatic" and slide.range == (-0.1, 0.1)
    assert spin.range is None and spin.torque_limit is None
    assert model.name == "odd" and absgen_name("odd-bot") == "odd_bot" and absgen_name("2nd link") == "n2nd_link"
    wheel = model.body("wheel")  # no child joint: the tip is its fixed frame, at (0, 0.03, −0.04)
    assert wheel.tip == (0.0, 0.03, -0.04) and wheel.length == pytest.approx(0.05)


def test_a_link_with_nothing_below_gets_the_minimum_length(tmp_path) -> None:
    urdf = ROBOT.replace('<origin xyz="0 0.03 -0.04" rpy="0 0 0"/><parent link="wheel"/>',
                         '<origin xyz="0 0 0" rpy="0 0 0"/><parent link="wheel"/>')
    wheel = load_model(_write(tmp_path, urdf)).body("wheel")
    assert wheel.tip == (0.0, 0.0, -MIN_LINK_LENGTH) and wheel.length == MIN_LINK_LENGTH


def test_overrides_and_contacts_apply(tmp_path) -> None:
    yaml = ("joints:\n  shoulder: {torque_limit: 3.0, max_speed: null, range: [-0.5, 0.5]}\n"
            "  slide: {actuated: false}\n  base: {range: {z: [0, 2]}}\n"
            "contacts:\n  t: {link: tip}\n  w: {body: wheel, point: [0, 0, -0.1], friction: 0.5}\n")
    model = load_model(_write(tmp_path, yaml=yaml))
    shoulder = next(j for j in model.joints if j.name == "shoulder")
    assert (shoulder.torque_limit, shoulder.max_speed, shoulder.range) == (3.0, None, (-0.5, 0.5))
    assert not next(j for j in model.joints if j.name == "slide").actuated
    assert model.joints[0].coordinate_ranges[2] == (0.0, 2.0)
    assert model.contacts[0].body == "wheel" and model.contacts[0].point == pytest.approx((0.0, 0.03, -0.04))
    assert model.contacts[1].friction == 0.5


@pytest.mark.parametrize(("yaml", "expected"), [
    ("joints:\n  elbow: {torque_limit: 3}\n", "odd.yaml:5: joints.elbow: no moving joint 'elbow'"),
    ("joints:\n  weld: {torque_limit: 3}\n", "(a fixed joint: it has no coordinate)"),
    ("joints:\n  shoulder: {axis: [1, 0, 0]}\n", "odd.yaml:5: joints.shoulder.axis: a URDF joint takes only"),
    ("contacts:\n  c: {link: hand}\n", "odd.yaml:5: contacts.c.link: no link 'hand' in the URDF"),
    ("bodies:\n  extra: {mass: 1, length: 1}\n", "odd.yaml:4: bodies: unknown field 'bodies'"),
    ("dimension: 2\n", "dimension must be 3"),
    ("joints:\n  shoulder: {range: [1.0, -1.0]}\n", "odd.yaml:5: joints.shoulder.range"),
])
def test_mistakes_in_the_yaml_name_their_line(tmp_path, yaml: str, expected: str) -> None:
    with pytest.raises(ModelError) as caught:
        load_model(_write(tmp_path, yaml=yaml))
    assert expected in str(caught.value)


@pytest.mark.parametrize(("change", "expected"), [
    (('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><mimic joint="shoulder"/>'), "joint spin: mimic joints are not"),
    (('name="spin" type="continuous"', 'name="spin" type="planar"'), "joint spin: a planar joint inside the tree"),
    (('name="spin" type="continuous"', 'name="spin" type="floating"'), "joint spin: a floating joint inside"),
    (('<parent link="wheel"/><child link="tip"/>', '<parent link="wheel"/><child link="arm"/>'),
     "joint tip_joint: link arm already has parent joint shoulder: a closed loop"),
    (('<child link="tip"/>', '<child link="hand"/>'), "joint tip_joint: link 'hand' is not defined"),
    (('<?xml version="1.0"?>', '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>'),
     "odd.urdf:1: a URDF with a DOCTYPE or entities is refused"),
    (('<robot name="odd-bot">', '<robot name="odd-bot"'), "not well-formed XML"),
    (('<mass value="0.3"/>', '<mass value="0.0"/>'), "link wheel: a moving link needs a mass > 0"),
    (('xyz="0.1 0.05 -0.02"', 'xyz="nan 0.05 -0.02"'), "joint shoulder: its origin, axis or limit holds a number"),
    (('<mass value="3.0"/>', '<mass value="inf"/>'), "link trunk: <inertial> holds a number that is not finite"),
    (('<axis xyz="0.3 0.5 -0.8"/>', '<axis xyz="0 0 0"/>'), "joint shoulder: axis [0.0, 0.0, 0.0] is not a direction"),
    (('xyz="0.1 0.05 -0.02"', 'xyz="a b c"'), "yourdfpy cannot read the URDF: could not convert"),
    (('"trunk"', '"world"'), "odd.urdf:3: the root link is called 'world'"),
])
def test_what_a_urdf_may_not_hold_is_refused_with_its_line(tmp_path, change, expected: str) -> None:
    urdf = ROBOT.replace(*change)
    assert urdf != ROBOT
    with pytest.raises(ModelError) as caught:
        load_model(_write(tmp_path, urdf))
    message = str(caught.value)
    assert expected in message and "odd.urdf" in message
    if expected.startswith("joint "):  # the joint's own line
        line = next(i for i, text in enumerate(urdf.splitlines(), 1) if f'name="{expected.split()[1].rstrip(":")}"' in text)
        assert f"odd.urdf:{line}:" in message


def test_package_uris_resolve_through_the_search_path(tmp_path) -> None:
    (tmp_path / "share" / "odd_description" / "urdf").mkdir(parents=True)
    (tmp_path / "share" / "odd_description" / "urdf" / "odd.urdf").write_text(ROBOT)
    text = ("name: odd\nformulation: relative\nrobot: {urdf: 'package://odd_description/urdf/odd.urdf', "
            "floating_base: true, package_path: [elsewhere, share]}\n" + TASK)
    assert len(parse_model(text, "odd.yaml", base=tmp_path).bodies) == 4
    for uri, expected in (("package://odd_description/../odd.urdf", "without '..'"),
                          ("package://other/urdf/odd.urdf", "package 'other' has no such file")):
        with pytest.raises(ModelError, match=expected):
            parse_model(text.replace("package://odd_description/urdf/odd.urdf", uri), "odd.yaml", base=tmp_path)


def test_the_urdf_bytes_enter_the_build_hash(tmp_path) -> None:
    urdf = ROBOT.replace('<joint name="shoulder" type="revolute">', '<joint name="shoulder" type="fixed">')
    path = _write(tmp_path, urdf, floating=False)  # one moving joint (spin): quick to generate
    layout = json.loads(generated_files(transcribe(load_model(path), "relative"))["layout.json"])
    assert layout["inputs"] == [{"file": "odd.urdf", "sha256": load_model(path).inputs[0][1]}]
    (tmp_path / "odd.urdf").write_text(urdf + "<!-- the same robot -->\n")
    changed = json.loads(generated_files(transcribe(load_model(path), "relative"))["layout.json"])
    assert changed["inputs"][0]["sha256"] != layout["inputs"][0]["sha256"]


def test_absgen_urdf_writes_a_model_file_that_loads(tmp_path) -> None:
    (tmp_path / "odd.urdf").write_text(ROBOT)
    runner = CliRunner()
    result = runner.invoke(main, ["urdf", str(tmp_path / "odd.urdf"), "--contacts", "tip,wheel",
                                  "--out", str(tmp_path / "start.yaml")])
    assert result.exit_code == 0, result.output
    text = (tmp_path / "start.yaml").read_text()
    assert "urdf: 'odd.urdf'" in text and "#   tip: frame on wheel" in text and "#   weld: fixed (merged)" in text
    model = load_model(tmp_path / "start.yaml")
    assert model.name == "odd_bot" and [c.name for c in model.contacts] == ["tip", "wheel"]
    dyn = derive(model, "relative")
    start = np.array([0.0 if x is None else x for x in model.task.initial.q])
    world = ca.Function("points", [dyn.q], [dyn.body_points()(dyn.q)])
    assert float(np.array(world(start))[2].min()) == pytest.approx(0.1, abs=1e-6)  # dropped from 0.1 m above the lowest point
    refused = runner.invoke(main, ["urdf", str(tmp_path / "odd.urdf"), "--out", str(tmp_path / "odd.urdf")])
    assert refused.exit_code == 1 and "which this command reads" in refused.output
    unknown = runner.invoke(main, ["urdf", str(tmp_path / "odd.urdf"), "--contacts", "hand"])
    assert unknown.exit_code == 1 and "no link 'hand'" in unknown.output
    maximal = runner.invoke(main, ["urdf", str(tmp_path / "odd.urdf"), "--formulation", "maximal",
                                   "--out", str(tmp_path / "maximal.yaml")])
    assert maximal.exit_code == 0, maximal.output
    model = load_model(tmp_path / "maximal.yaml")
    assert model.formulation == "maximal" and derive(model, "maximal").nq == 7 * len(model.bodies)


def _planar_text(model3) -> str:
    """The 2D model file of the URDF double pendulum's numbers: its (y, z) plane turned onto
    absgen's (x, z) plane (x_2d = −y_3d), Ixx as the planar inertia."""
    a, b = model3.bodies
    j1, j2 = model3.joints

    def planar(p):
        return [-p[1], p[2]]
    return f"""name: dp2
dimension: 2
formulation: relative
bodies:
  link1: {{mass: {a.mass}, length: 1.0, com: {planar(a.com)}, inertia: {a.inertia[0]}}}
  link2: {{mass: {b.mass}, length: 1.0, com: {planar(b.com)}, inertia: {b.inertia[0]}}}
joints:
  joint1: {{parent: world, child: link1, parent_point: {planar(j1.parent_point)}}}
  joint2: {{parent: link1, child: link2, parent_point: {planar(j2.parent_point)}}}
task: {{nodes: 5, time_step: 0.1, initial: {{q: [0, 0]}}, final: {{q: free, v: free}}}}
"""


def test_a_planar_double_pendulum_urdf_has_the_2d_models_dynamics() -> None:
    """The double pendulum swings about x: its 3D model from the URDF, turned so the axes are
    absgen's planar +y, has the mass matrix and gravity of the 2D model built from the same
    numbers, and the same bias: the same equations of motion in the same coordinates, so any
    task on them has the same optimum in both."""
    if robot_path("double_pendulum") is None:
        pytest.skip("example-robot-data is not installed")
    model3 = parse_model(model_text("double_pendulum"), "dp.yaml")
    # The products of inertia (1e-9 here) and the offsets along x do not enter a rotation about x.
    text = _planar_text(model3)
    model2 = parse_model(text, "dp2d.yaml")
    f2, f3 = derive(model2, "relative").functions(), derive(model3, "relative").functions()
    for q, v in np.random.default_rng(0).uniform(-2, 2, (20, 2, 2)):
        np.testing.assert_allclose(np.array(f3["mass_matrix"](q)), np.array(f2["mass_matrix"](q)), atol=1e-12)
        np.testing.assert_allclose(np.array(f3["bias"](q, v)), np.array(f2["bias"](q, v)), atol=1e-12)
        np.testing.assert_allclose(np.array(f3["gravity"](q)), np.array(f2["gravity"](q)), atol=1e-12)


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_the_double_pendulum_urdf_has_the_2d_models_optimum(tmp_path) -> None:
    """Built and solved (relative formulation, the same swing-up, the same Ipopt options): the 3D
    model of the URDF and the 2D model made from its numbers reach the same optimum, motion and
    objective to round-off (each from its own straight-line guess)."""
    if robot_path("double_pendulum") is None:
        pytest.skip("example-robot-data is not installed")
    import absgen
    from absgen.build.pipeline import build

    task = ("task: {nodes: 30, time_step: 0.05, torque_limit: 1.0, initial: {q: [0, 0], v: rest},\n"
            "       final: {q: [3.141592653589793, 0], v: rest}}\n")
    text3 = model_text("double_pendulum").split("contacts:")[0].replace("name: double_pendulum", "name: dp3") + task
    model3 = parse_model(text3, "dp3.yaml")
    (tmp_path / "dp3.yaml").write_text(text3)
    (tmp_path / "dp2.yaml").write_text(_planar_text(model3).split("task:")[0] + task)
    results = []
    for name in ("dp2", "dp3"):
        report = build(tmp_path / f"{name}.yaml", formulation="relative", out=tmp_path / "gen", name=name)
        results.append(absgen.load(report.path).solve(options={"mu_strategy": "monotone"}))
    planar, spatial = results
    assert planar.status_name == spatial.status_name == "Solve_Succeeded"
    assert spatial.objective == pytest.approx(planar.objective, rel=1e-9)
    np.testing.assert_allclose(spatial.joint_angles, planar.joint_angles, atol=1e-9)


def test_the_absolute_formulation_of_a_hand_written_urdf_is_the_same_motion(tmp_path) -> None:
    """Oblique axis, prismatic and continuous joints, rotated joint frames: at the absolute q of
    a joint-space state the constraints hold and Zᵀ M_abs Z = M (Z = ∂q_abs/∂q)."""
    from absgen.physics.coordinates import q_of_joints

    model = load_model(_write(tmp_path))
    rel, ab = derive(model, "relative"), derive(model, "absolute")
    joints, rates = ca.SX.sym("j", model.n_coordinates), ca.SX.sym("r", model.n_coordinates)
    to_absolute = q_of_joints(model, "absolute")
    q_abs = to_absolute(joints, rates)[0]
    Z = ca.Function("Z", [joints], [ca.jacobian(q_abs, joints)])
    phi = ca.Function("phi", [ab.q], [ab.phi])
    M_rel, M_abs = rel.functions()["mass_matrix"], ab.functions()["mass_matrix"]
    for q in np.random.default_rng(5).uniform(-1, 1, (10, model.n_coordinates)):
        qa = np.array(to_absolute(q, np.zeros_like(q))[0]).ravel()
        assert np.abs(np.array(phi(qa))).max() < 1e-12
        Zq = np.array(Z(q))
        np.testing.assert_allclose(Zq.T @ np.array(M_abs(qa)) @ Zq, np.array(M_rel(q)), atol=1e-12)


def test_package_uris_also_search_ros_package_path_and_installed_packages(tmp_path, monkeypatch) -> None:
    (tmp_path / "ros" / "odd_description").mkdir(parents=True)
    (tmp_path / "ros" / "odd_description" / "odd.urdf").write_text(ROBOT)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    text = ("name: odd\nformulation: relative\nrobot: {urdf: 'package://odd_description/odd.urdf', "
            "floating_base: true}\n" + TASK)
    assert len(parse_model(text, "odd.yaml", base=tmp_path).bodies) == 4
    if robot_path("solo12") is None:
        pytest.skip("example-robot-data is not installed")
    solo = text.replace("package://odd_description/odd.urdf",
                        "package://example-robot-data/robots/solo_description/robots/solo12.urdf")
    assert len(parse_model(solo, "solo.yaml", base=tmp_path).bodies) == 13


def test_absgen_urdf_names_an_installed_package_by_its_uri(tmp_path) -> None:
    if robot_path("solo12") is None:
        pytest.skip("example-robot-data is not installed")
    result = CliRunner().invoke(main, ["urdf", str(robot_path("solo12")), "--contacts", "FL_FOOT,FR_FOOT",
                                       "--out", str(tmp_path / "solo.yaml")])
    assert result.exit_code == 0, result.output
    text = (tmp_path / "solo.yaml").read_text()
    assert "urdf: 'package://example-robot-data/robots/solo_description/robots/solo12.urdf'" in text
    assert [c.name for c in load_model(tmp_path / "solo.yaml").contacts] == ["fl_foot", "fr_foot"]


@pytest.mark.parametrize("name", ["solo12_drop", "solo12_forward", "anymal_c_drop", "bolt_drop"])
def test_the_urdf_examples_load(name: str) -> None:
    """examples/urdf/ name the package's URDFs by package:// URI (docs/urdf.md has their solves)."""
    if robot_path("solo12") is None:
        pytest.skip("example-robot-data is not installed")
    from pathlib import Path

    model = load_model(Path(__file__).resolve().parent.parent / "examples" / "urdf" / f"{name}.yaml")
    assert model.inputs and model.floating_base is not None
    assert len(model.task.initial.q) == model.n_coordinates


def test_a_problem_in_what_came_from_the_urdf_names_the_robot_line(tmp_path) -> None:
    """An inertia that breaks the triangle inequalities (positive definite, so the URDF reader
    takes it) is caught by the 3D checks, at the line of `robot:` and the body's field."""
    urdf = ROBOT.replace('iyy="0.03" iyz="0.003" izz="0.025"/></inertial>\n  </link>\n  <link name="arm">',
                         'iyy="0.03" iyz="0.003" izz="0.2"/></inertial>\n  </link>\n  <link name="arm">', 1)
    assert urdf != ROBOT
    with pytest.raises(ModelError) as caught:
        load_model(_write(tmp_path, urdf))
    assert "odd.yaml:3: bodies.trunk.inertia" in str(caught.value)
