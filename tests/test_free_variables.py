"""No free variables in results (issue 19, item 4), found from the NLP's own sparsity.

``absgen.nlp.freedom.free_variables`` reads the Jacobian structure of the whole NLP as CasADi
assembles it (``Problem.flat_nlp``: every kernel at its node windows, no list of names) and
reports every variable that neither a defect, nor its bounds, nor an equality row that it cannot
absorb by itself ties to the motion. The hand count it must reproduce (docs/architecture.md,
"Collocation schemes", *The first node*): a_k enters a defect iff column j of the scheme's A has a
non-zero, j the point's place in its interval; the first column of backward Euler's A (0, 1) and
of Radau IIA's is zero, so a_0 enters no defect and absorbs node 0's dynamics rows, leaving u_0
(backward Euler only: Radau's start_control interpolates it), T_c,0 and the contact forces of
node 0 bound by nothing but their boxes; with time scaling s_0 is read by no step in any scheme.
Trapezoidal and Hermite–Simpson (A's first column ½; ⅚·… non-zero) leave only s_0.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

import pytest

from absgen.model import load_model
from absgen.nlp.freedom import free_variables
from absgen.nlp.problem import Problem
from absgen.nlp.schemes import SCHEMES
from absgen.nlp.transcription import _assign_offsets, transcribe

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

CASES = [("pendulum2", "relative"), ("hop2d", "relative"), ("hop2d", "absolute"), ("monoped3d", "absolute")]
"""No contacts; planar contacts with time scaling in both formulations; spatial contacts with
joint constraints (T_c) and time scaling."""

FORCES = {"hop2d": ("f_n", "f_pos", "f_neg"),
          "monoped3d": ("f_n", *(f"f_d{k}" for k in range(1, 9)))}
SLACKS = ("slip", "pen_contact", "pen_friction", "pen_slip")
"""The contact model's inequality slacks (collocation module docstring), by hand."""


@cache
def _problem(example: str, form: str, scheme: str) -> Problem:
    return transcribe(load_model(EXAMPLES / f"{example}.yaml"), form, nodes=3, scheme=scheme)


def _as_before(problem: Problem) -> Problem:
    """The problem as transcribed before issue 19: dynamics rows at every point, no start_point."""
    blocks = [replace(c, first=0, count=problem.N) if c.name == "dynamics" else c
              for c in problem.constraints if c.name != "start_point"]
    return replace(problem, constraints=_assign_offsets(blocks))


def _expected_before(example: str, form: str, scheme: str) -> set[tuple[int, str]]:
    """The hand count of the module docstring, as (node, block)."""
    problem = _problem(example, form, scheme)
    s = SCHEMES[scheme]
    free: set[str] = set()
    if not s.start_collocated:
        held_u = scheme == "implicit_euler"
        contacts = FORCES.get(example, ())
        if contacts or problem.dynamics.nc or held_u:
            free |= {"a", *contacts, *(("u",) if held_u else ()), *(("Tc",) if problem.dynamics.nc else ())}
    if problem.model.task.time_scaling is not None:
        free.add("s")
    return {(0, name) for name in free}


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("example,form", CASES)
def test_the_finder_reproduces_the_hand_count_on_the_old_transcription(example: str, form: str,
                                                                      scheme: str) -> None:
    """Without the start_point block and with node 0's dynamics rows, the finder names exactly
    the variables the hand count leaves free: the finder sees what it should."""
    found = free_variables(_as_before(_problem(example, form, scheme)))
    assert {(node, block) for node, block, _ in found.free} == _expected_before(example, form, scheme)


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("example,form", CASES)
def test_no_variable_is_left_free(example: str, form: str, scheme: str) -> None:
    """Every scheme, every case: nothing free; only the contact model's slacks stand apart."""
    found = free_variables(_problem(example, form, scheme))
    assert found.free == ()
    assert found.slack_blocks == (SLACKS if example in FORCES else ())


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_every_acceleration_enters_a_defect_but_an_uncollocated_start(scheme: str) -> None:
    """a_k is in a defect row at every point, but at point 0 of backward Euler and Radau IIA."""
    problem = _problem("hop2d", "relative", scheme)
    entered = free_variables(problem).in_defects
    missing = [k for k in range(problem.N) if (k, "a") not in entered]
    assert missing == ([] if SCHEMES[scheme].start_collocated else [0])
    assert all((k, "q") in entered and (k, "v") in entered for k in range(problem.N))


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_start_point_rows_by_hand(scheme: str) -> None:
    """monoped3d (absolute: nq 12, nu 3, nc 3, 1 contact, 8 friction directions, time scaling): backward
    Euler holds a (12), u (3), Tc (3), f_n and 8 friction forces (9) at 0 and ties s (28 rows); Radau the
    same but u; trapezoidal and Hermite–Simpson tie s only; node 0 has dynamics rows exactly when
    the start point is collocated."""
    problem = _problem("monoped3d", "absolute", scheme)
    block = next(c for c in problem.constraints if c.name == "start_point")
    dyn = next(c for c in problem.constraints if c.name == "dynamics")
    nq, nu, nc = problem.dynamics.nq, problem.dynamics.nu, problem.dynamics.nc
    held = {"implicit_euler": nq + nu + nc + 9, "radau3": nq + nc + 9}.get(scheme, 0)
    assert block.rows == held + 1 and block.row_names[-1] == "s"
    assert block.rows == {"implicit_euler": 28, "radau3": 25}.get(scheme, 1)
    assert (block.first, block.count, block.arity) == (0, 1, 2)
    assert (dyn.first, dyn.count) == ((0, problem.N) if SCHEMES[scheme].start_collocated else (1, problem.N - 1))
