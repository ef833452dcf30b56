"""What a solve returns: ``Result`` (named arrays, statistics, save and load) and ``Start`` (a
starting point carried over from another formulation).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import mesh as _mesh
from .blocks import find, has_block, point_spacing, problem_text, signature
from .result_file import (
    SCALARS,
    ResultFileError,
    check_derived,
    checked_arrays,
    checked_meta,
    checked_result_layout,
    json_entry,
    read_result_entries,
)
from .objective import Term, objective_terms
from .violations import DEFAULT_TOLERANCE, Violation, violated_rows

if TYPE_CHECKING:
    from .solver import Solver


@dataclass
class Result:
    """One solve: status, statistics, and the primal and dual solution, sliceable by name.

    x (n_x), g (n_g), lam_g (n_g) and lam_x (n_x, as z_L − z_U) are the raw vectors; ``res[name]``
    gives a per-node block ("q", "v", "a", "u", ...) as an (N × size) array. g and constr_viol
    (largest violation of the variable and constraint bounds) are computed by the runtime from the
    generated functions at the returned x, whatever Ipopt did; dual_inf is NaN when Ipopt stopped
    before computing it, objective is f(x) when Ipopt stopped before evaluating it.
    """

    layout: dict[str, Any]
    x: np.ndarray
    g: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    params: np.ndarray
    status: int
    status_name: str
    iterations: int
    objective: float
    constr_viol: float
    dual_inf: float
    solve_time: float
    eval_time: float
    evaluations: dict[str, int] = field(default_factory=dict)
    seed: int | None = None
    model_file: str | None = None
    """The model file this result was solved for, as ``absgen solve MODEL.yaml`` found it (an
    absolute path; None when solved from a folder or from Python unless assigned). Saved with
    the result so that ``absgen view`` / ``export`` / ``plot`` find the robot's shapes without
    ``--model``; they read it as a model file (data) and only if its robot hash is the
    layout's ``model_sha256``."""
    solver: Any = field(default=None, repr=False, compare=False)
    """The Solver whose joint-space maps (``joints_of_q``) give ``joint_angles``: set by
    ``Solver.solve``; for a loaded result pass it to ``Result.load`` or assign it."""
    last_audit: Any = field(default=None, repr=False, compare=False)
    """The ``Audit`` of the last ``audit()`` call (None before one; not saved), which
    ``summary`` reports."""

    @property
    def success(self) -> bool:
        """True when Ipopt converged (to tolerance or to its acceptable level)."""
        return self.status in (0, 1)

    @property
    def t(self) -> np.ndarray:
        """Times of every point (N,), s: t_0 = 0 and t_k = t_{k−1} + h_j·s_k·Δτ_k, h_j the
        step of point k's interval (h on a uniform mesh, h·m·f_j on the layout's "mesh"; s ≡ 1
        without time scaling; Δτ_k ≡ 1 for implicit Euler and trapezoidal, else the spacing of
        point k in its interval, layout ``collocation.tau``)."""
        h = self.param("h")[0]
        spacing = point_spacing(self.layout)
        uniform = self.layout.get("mesh") is None
        if uniform and not has_block(self.layout, "s"):
            if spacing is None:
                return h * np.arange(self.layout["N"])
            return np.concatenate([[0.0], np.cumsum(h * spacing)])
        stride = _mesh.stride_of(self.layout)
        steps = np.repeat(_mesh.layout_steps(self.layout, h), stride)
        if has_block(self.layout, "s"):
            steps = steps * self["s"][1:, 0]
        if spacing is not None:
            steps = steps * spacing
        return np.concatenate([[0.0], np.cumsum(steps)])

    @property
    def mesh(self) -> np.ndarray:
        """The fractions of the mesh this result was solved on (uniform 1/m when uniform)."""
        return _mesh.fractions_of(self.layout)

    def param(self, name: str) -> np.ndarray:
        """The value of parameter block ``name`` used in this solve."""
        block = find(self.layout["params"], name, "parameter")
        return self.params[block["offset"]:block["offset"] + block["size"]]

    def __getitem__(self, name: str) -> np.ndarray:
        block = find(self.layout["node"], name, "variable block")
        nodes = self.x.reshape(self.layout["N"], self.layout["nz"])
        return nodes[:, block["offset"]:block["offset"] + block["size"]]

    @property
    def joint_angles(self) -> np.ndarray:
        """Joint coordinates (N × nj), whatever the formulation: q mapped through the solver's
        compiled ``joints_of_q`` (see ``Result.solver``), or q itself where the layout says the
        joint coordinates are q (``joints_are_q``: a relative formulation)."""
        if self.solver is None and self.layout.get("joints_are_q"):
            return self["q"].copy()
        return self._maps().joints_of_q(self["q"])

    @property
    def joint_rates(self) -> np.ndarray:
        """Joint rates (N × nj), whatever the formulation: v mapped like ``joint_angles``."""
        if self.solver is None and self.layout.get("joints_are_q"):
            return self["v"].copy()
        return self._maps().joints_of_q(self["q"], self["v"])[1]

    def attach(self, solver: Solver) -> Result:
        """Give this result its problem's solver, whose joint-space maps ``joint_angles``,
        ``joint_rates`` and ``Solver.guess_from`` use; ValueError for another problem's solver."""
        if signature(solver.layout) != signature(self.layout):
            raise ValueError(f"that solver solves {problem_text(solver.layout)}, but this result "
                             f"belongs to {problem_text(self.layout)}; attach that problem's solver")
        self.solver = solver
        return self

    def _maps(self) -> Solver:
        """The solver that maps this result's q to joint coordinates, checked to be its problem's."""
        if self.solver is None:
            raise ValueError("this Result has no solver to map q to joint coordinates (a loaded "
                             "result does not carry one): pass it, Result.load(path, "
                             "solver=absgen.load(FOLDER)), or set result.solver = solver")
        if signature(self.solver.layout) != signature(self.layout):
            raise ValueError(f"result.solver solves {problem_text(self.solver.layout)}, but this "
                             f"result belongs to {problem_text(self.layout)}; attach that problem's solver")
        return self.solver

    def constraint(self, name: str) -> np.ndarray:
        """Values of constraint block ``name``, one row per instance (count × rows)."""
        block = find(self.layout["constraints"], name, "constraint block")
        rows = self.g[block["offset"]:block["offset"] + block["count"] * block["rows"]]
        return rows.reshape(block["count"], block["rows"])

    def objective_terms(self) -> list[Term]:
        """The objective split into its terms (effort, time, penalty: absgen.runtime.objective),
        each evaluated with its weight alone, and shown as 0 with a note where Ipopt's bound
        relaxation took a term that cannot be negative a little below 0. Needs the result's solver."""
        return objective_terms(self, self._maps())

    def violated_rows(self, tolerance: float = DEFAULT_TOLERANCE, limit: int | None = 10) -> list[Violation]:
        """The constraint rows this solution leaves outside their bounds by more than
        ``tolerance``, worst first, each with its block, row name and node (absgen.runtime.violations):
        what to look at when a solve did not converge."""
        return violated_rows(self.layout, self.g, tolerance, limit)

    def to(self, solver: Solver) -> Start:
        """This solution carried over to ``solver`` (another formulation of the same model and
        task): see ``Solver.guess_from``."""
        return solver.guess_from(self)

    def summary(self) -> str:
        """One line for people: status, objective, iterations, time, and the verdict of the
        physics audit once ``audit()`` has run (``audit not run`` before)."""
        verdict = "audit not run" if self.last_audit is None else self.last_audit.summary()
        return (f"{self.status_name}: objective {self.objective:.6g}, {self.iterations} iterations, "
                f"{1e3 * self.solve_time:.1f} ms, max violation {self.constr_viol:.1e}; {verdict}")

    def audit(self, position_tolerance: float | None = None, energy_tolerance: float | None = None) -> Any:
        """Re-simulate every interval with an accurate integrator of the true dynamics and compare
        (``absgen.runtime.audit``: per-interval joint-space position and velocity errors, energy balance
        against the work of the actuators and contact forces, the worst intervals, PASS/FAIL
        against POSITION_TOLERANCE, 1e-3 m or rad, and ENERGY_TOLERANCE, 1 % of the motion's
        energy scale). Needs the result's solver (its compiled dynamics terms): attached by
        ``Solver.solve``, or ``Result.load(path, solver=...)``. Stored as ``last_audit``."""
        module = _audit_module()
        given = {k: v for k, v in (("position_tolerance", position_tolerance),
                                   ("energy_tolerance", energy_tolerance)) if v is not None}
        self.last_audit = module.audit(self, **given)
        return self.last_audit

    def plot(self, path: str | Path | None = None) -> Any:
        """The trajectories as a matplotlib Figure, also written as PNG to ``path`` if given
        (``absgen.view.plot.plot_result``; needs absgen's ``plot`` extra, i.e. matplotlib)."""
        from absgen.view.plot import plot_result

        return plot_result(self, path)

    def animate(self, source: Any, path: str | Path) -> Path:
        """Write an animated GIF of this motion to ``path``; ``source`` places the bodies: the
        Solver that produced this result, the Model, or body points (``absgen.view.plot.animate_result``)."""
        from absgen.view.plot import animate_result

        return animate_result(self, source, path)

    def view(self, model: Any = None, html: str | Path | None = None, meshes: bool = True) -> Any:
        """The motion in a 3D browser viewer (Meshcat: bodies as the model's shapes, feet, force
        arrows, ground, time slider, play/pause; ``absgen.view.browser``; needs absgen's ``view``
        extra, i.e. meshcat). ``model`` is the Model this result was solved for (default: the
        model file it records, ``model_file``, checked to be the same robot). Returns a View:
        shown inline when it is a Jupyter cell's value; written as one self-contained page to
        ``html`` when given; else opened in the default browser. ``meshes``: a URDF robot's
        visual meshes (False: cylinders, as for any model)."""
        from absgen.view.browser import view_result

        return view_result(self, model, html, meshes=meshes)

    def samples(self, rate: float | None = None, model: Any = None) -> Any:
        """This motion as a table (``absgen.runtime.samples.Table``: named columns, their units):
        one row per sample at ``rate`` Hz (default: one per collocation point), resampled by the
        collocation scheme's own interpolation; the columns of ``absgen export`` (docs/export.md).
        ``model`` (the Model it was solved for) gives the contact positions and, without an
        attached solver, the joint angles; it is checked to be this result's robot."""
        from . import samples

        joints = points = None
        if model is not None:
            from absgen.physics.evaluate import check_model_of, model_maps

            check_model_of(model, self.layout, "model")
            maps = model_maps(model, self.layout["formulation"])
            points = maps.contact_points
            joints = None if self.solver is not None else maps.joints
        return samples.sample_table(self, rate, joints=joints, contact_points=points)

    def to_frame(self, rate: float | None = None, model: Any = None) -> Any:
        """``samples(rate, model)`` as a pandas DataFrame (pandas is the ``export`` extra), its
        column units in ``frame.attrs["units"]``."""
        try:
            import pandas
        except ImportError:
            raise ImportError("Result.to_frame needs pandas: pip install 'absgen[export]' (or "
                              "pandas); Result.samples() gives the same columns without it") from None
        table = self.samples(rate, model)
        frame = pandas.DataFrame(table.columns)
        frame.attrs["units"] = dict(table.units)
        return frame

    def save(self, path: str | Path) -> None:
        """Write this result to ``path`` (numpy .npz format, whatever the suffix) for ``Result.load``."""
        meta = {k: getattr(self, k) for k in SCALARS}
        meta["evaluations"] = self.evaluations
        meta["seed"] = self.seed
        meta["model_file"] = self.model_file
        with open(path, "wb") as f:  # a file object: numpy would append ".npz" to a bare name
            np.savez(f, x=self.x, g=self.g, lam_g=self.lam_g, lam_x=self.lam_x, params=self.params,
                     meta=json.dumps(meta), layout=json.dumps(self.layout))

    @classmethod
    def load(cls, path: str | Path, solver: Solver | None = None) -> Result:
        """Read a result written by ``save``; ``solver`` (its problem's, optional) gives it the
        joint-space maps that ``joint_angles`` and ``Solver.guess_from`` need.

        A result file is data from anywhere, read as carefully as a model file: only a regular
        file of at most MAX_RESULT_BYTES, never unpickled, every array checked for dtype, shape
        and finiteness against the layout it carries, and that layout for the types and sizes the
        runtime slices by. ResultFileError (a ValueError) names the file and the bad field;
        FileNotFoundError for a missing file."""
        entries = read_result_entries(path)
        try:
            layout = checked_result_layout(json_entry(entries, "layout"))
            meta = checked_meta(json_entry(entries, "meta"))
            arrays = checked_arrays(entries, layout)
            result = cls(layout=layout, **arrays, **meta)
            check_derived(result)
        except ResultFileError as exc:
            raise ResultFileError(f"{path}: {exc}") from None
        return result.attach(solver) if solver is not None else result


def _audit_module() -> Any:
    """The audit module of this runtime package (absgen's own, or a generated folder's copy; both
    need only numpy), imported when a result is first audited."""
    from . import audit

    return audit




@dataclass(frozen=True)
class Start:
    """A starting point for ``Solver.solve(guess=...)``: carried over from another formulation's
    result by ``Solver.guess_from``, or moved forward in time by ``Solver.shifted``. x, and
    multipliers lam_g, lam_x (warm start), plus which blocks were carried over and which were
    reset to zero (``carried`` / ``reset``: names)."""

    layout: dict[str, Any]
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    carried: tuple[str, ...]
    reset: tuple[str, ...]
    solver: Any = field(default=None, repr=False, compare=False)
    """The Solver of ``layout`` (its joint-space maps), so a Start can be carried over again."""
    neighbour: bool = False
    """True when the Start is a guess for a neighbouring problem (other parameters: a shifted
    start, ``Solver.shifted``), whose multipliers are only near the ones it converges to."""


def is_result(obj: Any) -> bool:
    """True for a Result of any absgen runtime copy (each generated folder carries its own)."""
    return all(hasattr(obj, attr) for attr in ("x", "lam_g", "lam_x", "layout", "status_name"))


def is_start(obj: Any) -> bool:
    return all(hasattr(obj, attr) for attr in ("x", "lam_g", "lam_x", "layout", "carried", "reset"))
