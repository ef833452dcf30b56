"""Maximal coordinates in model files, the formulation choices, size estimates, the C header and
the constraint rows' meanings.

Cheap: no compiling, no solving. The sizes are hand counts (7 coordinates per body; a norm row per
body, 3 point rows per joint, 2 for a prismatic one, none for the floating base, plus the
absolute formulation's rotational rows) checked against the transcription."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_spatial_dynamics import TREES, random_tree

from absgen.cli.build import targets
from absgen.codegen.generate import generated_files
from absgen.model import FORMULATIONS, ModelError, parse_model
from absgen.model.limits import estimate_build, maximal_rows, variables_per_node
from absgen.model.loader import SCHEMA_PATH, load_model
from absgen.model.types import PAIR, formulations_for
from absgen.nlp.transcription import transcribe
from absgen.physics import maximal
from absgen.physics.coordinates import build_coordinates
from absgen.physics.joint_kinematics import constraint_meanings

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _with_formulation(stem: str, formulation: str) -> str:
    text = (EXAMPLES / f"{stem}.yaml").read_text()
    lines = [f"formulation: {formulation}" if line.startswith("formulation:") else line
             for line in text.splitlines()]
    return "\n".join(lines) + "\n"


def test_schema_lists_every_formulation() -> None:
    schema = json.loads(SCHEMA_PATH.read_text())
    assert schema["properties"]["formulation"]["enum"] == list(FORMULATIONS) == ["absolute", "relative", "maximal"]


def test_a_spatial_model_file_may_name_maximal() -> None:
    model = parse_model(_with_formulation("monoped3d", "maximal"), source="monoped3d.yaml", base=EXAMPLES)
    assert model.formulation == "maximal"
    assert transcribe(model, None, 5).formulation == "maximal"  # the file's formulation is the default
    assert formulations_for(3) == FORMULATIONS


def test_a_planar_model_naming_maximal_is_refused_at_its_line() -> None:
    text = _with_formulation("pendulum2", "maximal")
    line = 1 + next(i for i, row in enumerate(text.splitlines()) if row.startswith("formulation:"))
    with pytest.raises(ModelError) as info:
        parse_model(text, source="pendulum2.yaml")
    (problem,) = info.value.problems
    assert (problem.file, problem.line, problem.path) == ("pendulum2.yaml", line, "formulation")
    assert "3D models" in problem.message and "absolute or relative" in problem.message
    assert "dimension: 3" in problem.message
    assert f"pendulum2.yaml:{line}: formulation:" in str(info.value)


def test_both_and_all_choose_the_builds() -> None:
    spatial, planar = load_model(EXAMPLES / "monoped3d.yaml"), load_model(EXAMPLES / "pendulum2.yaml")
    assert targets(spatial, "both", None) == [(f, f"monoped3d_{f}") for f in PAIR]
    assert targets(spatial, "all", "m") == [("absolute", "m_absolute"), ("relative", "m_relative"),
                                            ("maximal", "m_maximal")]
    assert targets(planar, "all", None) == targets(planar, "both", None)
    assert targets(spatial, "maximal", None) == [("maximal", "monoped3d")]


@pytest.mark.parametrize("stem", ["monoped3d", "pendulum_ball3d"])
def test_maximal_size_estimate_counts_what_is_transcribed(stem: str) -> None:
    model = load_model(EXAMPLES / f"{stem}.yaml")
    problem = transcribe(model, "maximal", 5)
    assert maximal_rows(model) == problem.dynamics.nc
    # like the other formulations', the estimate counts one variable more per node than there are
    for form in ("absolute", "maximal"):
        actual = transcribe(model, form, 5).n_x / 5
        assert 0 <= variables_per_node(model, form) - actual <= 1
    monoped = load_model(EXAMPLES / "monoped3d.yaml")
    assert estimate_build(monoped, None, "maximal").c_bytes == pytest.approx(2.21e6, rel=0.01)


def test_header_names_the_formulation() -> None:
    model = load_model(EXAMPLES / "pendulum_ball3d.yaml")
    for index, form in enumerate(FORMULATIONS):
        files = generated_files(transcribe(model, form, 5))
        header = files["pendulum_ball3d.h"].decode()
        assert f"#define PENDULUM_BALL3D_FORMULATION {index}\n" in header
        assert f"#define PENDULUM_BALL3D_FORMULATION_{form.upper()} {index}\n" in header
        assert f'#define PENDULUM_BALL3D_FORMULATION_NAME "{form}"\n' in header
        assert f"#define PENDULUM_BALL3D_ABSOLUTE {int(form == 'absolute')}\n" in header


@pytest.mark.parametrize("case", [*range(len(TREES)), "monoped3d"])
def test_maximal_constraint_meanings_follow_the_rows(case: int | str) -> None:
    """One meaning per row of φ, of the row's kind (``maximal.row_kinds``): a norm row names its
    body, a world point row its axis (``<joint>.force.x`` is "force along world x"), a prismatic
    joint's two its cross axes, and the rotational rows are the absolute formulation's."""
    model = load_model(EXAMPLES / f"{case}.yaml") if isinstance(case, str) else random_tree(*TREES[case])
    coords = build_coordinates(model, "maximal")
    meanings = constraint_meanings(model.joints, "maximal")
    assert len(meanings) == len(coords.constraint_names)
    absolute = iter(constraint_meanings(model.joints, "absolute"))
    for name, meaning, (joint, kind) in zip(coords.constraint_names, meanings, maximal.row_kinds(model), strict=True):
        if kind == "norm":
            assert meaning == f"{name.removesuffix('.norm')}: quaternion norm"
        elif kind == "torque":
            assert meaning == next(absolute)
        elif name[-1] in "xyz":
            assert meaning == f"{joint}: force along world {name[-1]}"
        else:
            assert meaning.startswith(f"{joint}: force along ") and "world" not in meaning
    assert next(absolute, None) is None
