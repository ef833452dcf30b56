"""Size limits: refuse a model whose build cannot fit this machine, before deriving anything.

Hard limits (also in schema.json): at most ``MAX_NODES`` collocation nodes, ``MAX_BODIES``
bodies (and so joints) and ``MAX_CONTACTS`` contacts. Within them, the cost of a build is
estimated from the model's shape alone, without deriving anything:

- generated C grows with the number of links n and, much faster, with how deep the tree is: in
  both formulations a body's kinematics involve every ancestor, and the mass matrix, Coriolis
  terms and their derivatives couple every ancestor pair. ``coupling(model)`` counts that:
  S = Σ over bodies b, Σ over b and its ancestors a, of depth(a) — n(n+1)(n+2)/6 for an n-link
  chain (so C grows like n³), about 3n for a star of n legs on one body (C grows like n);
- compiling that C with gcc -O2 takes time and memory that grow faster than its size;
- the NLP has N·nz variables (nz per node ≈ 3 nq + nu + 8 per contact + 1), and Ipopt with MUMPS
  needs memory for the Jacobian, Hessian and their factors, growing like N·nz².

The coefficients are measured on this project's machine (docs/model-format.md, "Limits", lists
the numbers). The estimate errs high: a build refused here would have taken over
``MAX_BUILD_SECONDS`` or ``MAX_MEMORY_BYTES``; one allowed may still take minutes.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass

from .errors import Issue, ModelError, ModelProblem
from .types import MAXIMAL, WORLD, Model

MAX_NODES = 10_000
"""Most collocation nodes (task.nodes, or the nodes a build or solve asks for)."""
MAX_BODIES = 64
"""Most bodies (each has one joint, so also the most joints)."""
MAX_CONTACTS = 64
"""Most contact points."""

MAX_BUILD_SECONDS = 1800.0
"""Longest estimated compile time accepted, s (half an hour on 2 cores)."""
MAX_MEMORY_BYTES = 24 * 2**30
"""Most estimated memory for deriving, compiling or solving, bytes (24 GiB)."""

# Generated C bytes ≈ BASE + PER_LINK·n + PER_CONTACT·contacts + PER_COUPLING·S (module docstring),
# fitted (rounded up) to chains of 2..24 links, stars of 16 and 32 links and the examples; the
# base includes about 12 kB for the three joint-space map kernels and 12 kB for the dynamics-terms
# kernel of the audit (absgen.nlp.kernels; 7–11 kB for the planar examples, growing with S), and the
# driver (about 43 kB since it places its blocks at a run-time mesh and carries NAME_tune_process),
# and about 10 kB for the first node's start_point kernel (issue 19: 9.5 kB on chain4, 10 kB on hop2d).
C_BYTES_BASE = {"absolute": 106_000, "relative": 106_000, "maximal": 106_000}
C_BYTES_PER_LINK = {"absolute": 12_000, "relative": 20_000}
C_BYTES_PER_CONTACT = 20_000
C_BYTES_PER_COUPLING = {"absolute": 2_000, "relative": 5_500}

# gcc -O2 on the kernels: seconds ≈ COMPILE_RATE·C·(C/C_REF)^COMPILE_GROWTH, and peak memory
# ≈ COMPILE_BYTES_PER_BYTE·C (plus what the derivation holds, DERIVE_BYTES_PER_BYTE·C).
C_REF = 577_000
COMPILE_RATE = 14e-6
COMPILE_GROWTH = 0.6
COMPILE_BYTES_PER_BYTE = 400
DERIVE_BYTES_PER_BYTE = 25
BASE_MEMORY_BYTES = 200 * 2**20
# The build splits every kernel over codegen.SPLIT_BYTES into its own file and compiles large files
# at -O1 or -O0 (codegen.compile_flags), so its compile time grows about linearly with C rather
# than like the single -O2 file of COMPILE_RATE. Measured on the spatial quadruped (gcc CPU
# seconds, summed over the files, getrusage of the children; benchmarks/bench_quadruped.py):
# 39.7 s for 6.58 MB (absolute, -O2/-O1) and 42.6 s for 21.3 MB (relative, -O1/-O0): 6.0 and
# 2.0 µs per byte. Spatial models use 8 µs per byte (erring high; the -O2 and -O1 files cost
# about 4 µs per byte, -O0 ones 1.4). Planar models keep the formula above (their kernels are
# small enough to compile at -O2).
COMPILE_SECONDS_PER_BYTE_SPATIAL = 8e-6

# Spatial (dimension 3) models: the coupling term per (body, ancestor) pair is far larger (3 × 3
# rotations, three angles per body, gyroscopic terms). Measured on this machine, the kernels' C
# (every ``*_kernels*`` file) of the examples: monoped3d (S = 10) 0.96 MB absolute / 2.48 MB
# relative, quadruped3d (S = 70) 6.58 MB / 21.3 MB. Per unit of S, after the base, link and
# contact terms: absolute 79 kB (monoped) and 87 kB (quadruped), relative 229 kB and 296 kB;
# rounded up to 90 kB and 300 kB so that the estimate errs high on both; absolute 95 kB since
# the audit's dynamics-terms kernel (quadruped3d absolute: 6.94 MB in all). A 3D contact has 8
# friction directions (2 in the plane): 3 × the C of a planar one.
#
# The relative formulation's inverse dynamics is now the recursive Newton–Euler pass
# (absgen.physics.rnea), whose kernels are 2.4-3.8x smaller: monoped3d 1.07 MB, quadruped3d
# 5.72 MB (Solo-12 3.88 MB, ANYmal C 5.58 MB; benchmarks/bench_rnea.py). Its size grows with the
# bodies rather than with S, so a per-S fit is loose: 90 kB per unit of S errs high on all four
# (1.06x the monoped, 1.2x the quadruped, 1.4x ANYmal C, 2x Solo-12). The closed form
# (ABSGEN_INVERSE_DYNAMICS=lagrange, the value physics.dynamics reads) keeps its 300 kB.
C_BYTES_PER_COUPLING_SPATIAL = {"absolute": 95_000, "relative": 90_000}
# Maximal coordinates (spatial only): each body's dynamics and each joint's rows involve that
# body and its parent alone, so the C grows with the bodies, not with S. Measured (every generated
# .c and .h, 2026-12-22): monoped3d 1.97 MB (3 bodies, 1 contact), quadruped3d 8.06 MB (12 bodies,
# 4 contacts); with 60 kB per contact that is 656 kB per body, rounded up to 680 kB (the estimate
# is then 1.12x the monoped's, 1.06x the quadruped's).
C_BYTES_PER_BODY_MAXIMAL = 680_000
C_BYTES_PER_COUPLING_SPATIAL_CLOSED_FORM = 300_000
C_BYTES_PER_CONTACT_SPATIAL = 60_000
FRICTION_DIRECTIONS = {2: 2, 3: 8}
"""K, the friction directions of a contact's polygonal cone, by dimension."""

# Ipopt + MUMPS: bytes ≈ SOLVE_BYTES_PER_ENTRY · N · nz² (dense per-node blocks, with fill-in);
# a bound from the KKT structure (block-banded, half-bandwidth ~2 nz), not a measurement.
SOLVE_BYTES_PER_ENTRY = 100


@dataclass(frozen=True)
class BuildEstimate:
    """What building and solving one formulation of a model is expected to cost.

    c_bytes: generated C, bytes. compile_seconds: gcc on it (one -O2 file in the plane; the split
    build for a spatial model). build_memory: peak bytes while deriving and compiling.
    solve_memory: bytes Ipopt and MUMPS need for ``nodes`` nodes.
    """

    formulation: str
    nodes: int
    c_bytes: float
    compile_seconds: float
    build_memory: float
    solve_memory: float


def coupling(model: Model) -> int:
    """S = Σ_b Σ_{a ∈ {b} ∪ ancestors(b)} depth(a), depth 1 for a body on the world (or the floating
    base's body): the number of (body, ancestor) pairs weighted by how long the ancestor's own
    chain is. n(n+1)(n+2)/6 for an n-link chain."""
    parent = {j.child: j.parent for j in model.joints}
    depth: dict[str, int] = {}
    for joint in model.joints:  # topological order: parents first
        depth[joint.child] = 1 if joint.parent == WORLD else depth[joint.parent] + 1
    total = 0
    for body in depth:
        current: str = body
        while current != WORLD:
            total += depth[current]
            current = parent[current]
    return total


def variables_per_node(model: Model, formulation: str | None = None) -> int:
    """nz, about: q, v, a per coordinate of ``formulation`` (default the model's; a spatial
    absolute model has its joints' translations and three world angles per body), u per actuated
    coordinate, a constraint torque per joint-constraint row (spatial absolute), 6 + K per
    contact (K friction directions: 8 in 2D, 14 in 3D) and 1 for time scaling. Maximal
    coordinates: 7 per body and a multiplier per constraint row (``maximal_rows``)."""
    form = formulation if formulation in C_BYTES_BASE else model.formulation
    absolute = form == "absolute"
    spatial = model.dimension == 3
    nq = sum(j.kind.absolute_coordinates for j in model.joints) if absolute and spatial else model.n_coordinates
    torques = sum(j.kind.constraint_torques for j in model.joints) if absolute and spatial else 0
    if form == MAXIMAL:
        nq, torques = 7 * len(model.bodies), maximal_rows(model)
    nu = sum(len(j.coordinate_torque_limits) for j in model.joints)
    per_contact = 6 + FRICTION_DIRECTIONS.get(model.dimension, 2)
    return 3 * nq + nu + torques + per_contact * len(model.contacts) + 1


def maximal_rows(model: Model) -> int:
    """nc of maximal coordinates: per body its quaternion's norm row, per joint 6 − its absolute
    coordinates point rows (3; a prismatic joint 2; a floating base 0) and its rotational rows."""
    return len(model.bodies) + sum(j.kind.point_rows + j.kind.constraint_torques for j in model.joints)


def estimate_build(model: Model, nodes: int | None = None, formulation: str | None = None) -> BuildEstimate:
    """The cost of building ``formulation`` (default the model's) of ``model`` with ``nodes`` nodes
    (default task.nodes), from the calibrated formulas above."""
    form = formulation if formulation in C_BYTES_BASE else model.formulation
    n_nodes = model.task.nodes if nodes is None else nodes
    spatial = model.dimension == 3
    per_coupling = (C_BYTES_PER_COUPLING_SPATIAL if spatial else C_BYTES_PER_COUPLING).get(form, 0)
    if spatial and form == "relative" and os.environ.get("ABSGEN_INVERSE_DYNAMICS") == "lagrange":
        per_coupling = C_BYTES_PER_COUPLING_SPATIAL_CLOSED_FORM
    per_contact = C_BYTES_PER_CONTACT_SPATIAL if spatial else C_BYTES_PER_CONTACT
    if form == MAXIMAL:
        c_bytes = (C_BYTES_BASE[form] + C_BYTES_PER_BODY_MAXIMAL * len(model.bodies)
                   + per_contact * len(model.contacts))
    else:
        c_bytes = (C_BYTES_BASE[form] + C_BYTES_PER_LINK[form] * len(model.bodies)
                   + per_contact * len(model.contacts) + per_coupling * coupling(model))
    compile_seconds = (COMPILE_SECONDS_PER_BYTE_SPATIAL * c_bytes if spatial
                       else COMPILE_RATE * c_bytes * (c_bytes / C_REF) ** COMPILE_GROWTH)
    build_memory = BASE_MEMORY_BYTES + (COMPILE_BYTES_PER_BYTE + DERIVE_BYTES_PER_BYTE) * c_bytes
    solve_memory = BASE_MEMORY_BYTES + SOLVE_BYTES_PER_ENTRY * n_nodes * variables_per_node(model, form) ** 2
    return BuildEstimate(form, n_nodes, c_bytes, compile_seconds, build_memory, solve_memory)


def size_issues(model: Model, nodes: int | None = None, formulation: str | None = None,
                nodes_field: str = "task.nodes") -> Iterator[Issue]:
    """Why ``model`` cannot be built here, as (field path, message) pairs; nothing if it can."""
    if nodes is not None and not 2 <= nodes <= MAX_NODES:
        yield (nodes_field,), f"expected an integer from 2 to {MAX_NODES} nodes, got {nodes}"
        return
    cost = estimate_build(model, nodes, formulation)
    what = f"the {cost.formulation} formulation of {len(model.bodies)} bodies"
    if cost.compile_seconds > MAX_BUILD_SECONDS or cost.build_memory > MAX_MEMORY_BYTES:
        yield ("bodies",), (
            f"{what} (chains up to {_depth(model)} links deep) is too large to build here: about "
            f"{_bytes(cost.c_bytes)} of C, estimated {_duration(cost.compile_seconds)} to compile "
            f"(limit {_duration(MAX_BUILD_SECONDS)}) and {_bytes(cost.build_memory)} of memory "
            f"(limit {_bytes(MAX_MEMORY_BYTES)}); use fewer links or a shallower tree "
            "(see docs/model-format.md, Limits)"
        )
    if cost.solve_memory > MAX_MEMORY_BYTES:
        yield (nodes_field,), (
            f"{cost.nodes} nodes of {variables_per_node(model, cost.formulation)} variables each need about "
            f"{_bytes(cost.solve_memory)} to solve (limit {_bytes(MAX_MEMORY_BYTES)}); "
            f"use at most {_max_nodes(model, cost.formulation)} nodes"
        )


def check_size(model: Model, nodes: int | None = None, formulation: str | None = None) -> None:
    """Raise ModelError if building (and solving) ``model`` with ``nodes`` nodes (default
    task.nodes) in ``formulation`` (default the model's) would not fit this machine.

    Called by ``load_model`` for the file's own node count, and by ``build()`` before deriving,
    for the nodes and formulation it was asked for (field ``--nodes`` when they are given)."""
    field = "task.nodes" if nodes is None else "--nodes"
    issues = list(size_issues(model, nodes, formulation, field))
    if issues:
        source = model.source or model.name
        raise ModelError([ModelProblem(source, None, ".".join(path), message) for path, message in issues])


def _depth(model: Model) -> int:
    """Links on the longest chain from the world to a body."""
    depth: dict[str, int] = {}
    for joint in model.joints:
        depth[joint.child] = 1 if joint.parent == WORLD else depth[joint.parent] + 1
    return max(depth.values(), default=0)


def _max_nodes(model: Model, formulation: str) -> int:
    """The most nodes whose solve fits MAX_MEMORY_BYTES (at least 2)."""
    per_node = SOLVE_BYTES_PER_ENTRY * variables_per_node(model, formulation) ** 2
    return max(2, min(MAX_NODES, int((MAX_MEMORY_BYTES - BASE_MEMORY_BYTES) // per_node)))


def _bytes(value: float) -> str:
    """'1.5 GiB', '320 MiB', '12 KiB'."""
    for unit, size in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if value >= size:
            return f"{value / size:.3g} {unit}"
    return f"{value:.0f} bytes"


def _duration(seconds: float) -> str:
    """'2.5 h', '14 min', '30 s'."""
    if seconds >= 3600:
        return f"{seconds / 3600:.3g} h"
    if seconds >= 60:
        return f"{seconds / 60:.3g} min"
    return f"{seconds:.2g} s"
