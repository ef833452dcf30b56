"""Solve a compiled absgen problem from Python: named numpy arrays in, named arrays out.

The runtime package needs only numpy and cffi, never casadi or sympy: codegen copies it whole
into every generated folder (as the package ``_absgen_runtime``) so that folder imports on its own.

Sizes, from ``layout.json``: N nodes, nz variables per node, n_x = N·nz, n_g constraints,
n_p parameters. ``res["q"]`` is an (N × nq) array, one row per node.

Everything handed to the compiled C is checked here first, with a message naming the argument,
what is allowed and what was given: arrays must be real, finite (bounds may be ±inf, never NaN)
and of the right size, parameters inside their ranges (layout.json), Ipopt options known to the
linked Ipopt with a value of its type and range. A folder is checked against the SHA-256 sums in
its build.json before its compiled module is imported, and the module's compiled sizes against
its layout.json, so a damaged folder raises ``DamagedFolderError`` instead of corrupting memory;
the compiled module must also be a complete ELF object (``elf_problem``), since dlopen of a
truncated one dies with SIGBUS. A solver folder is code, trusted like any compiled library; a
result file is data: ``Result.load`` reads only a bounded regular file, never unpickles, and
checks every entry against the layout it carries (``ResultFileError``). A mesh whose solve would
not fit in memory is refused before anything is allocated (``MeshTooLargeError``).
"""

from __future__ import annotations

import hashlib
import math
import sys
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import mesh as _mesh
from . import tuning as _tuning
from . import warm as _warm
from .blocks import (
    bounds_array,
    constraint_bounds,
    problem_text,
    signature,
    violation,
    x_place,
)
from .carry import carry_over, carry_over_problem
from .folder import (
    BUILD_RECORD,
    DamagedFolderError,
    check_compiled_layout,
    verify_folder,
)
from .guesses import Guesses
from .memory import check_solve_memory
from .options import (
    DEFAULT_OPTIONS,
    SPATIAL_OPTIONS,
    WARM_START_OPTIONS,
    checked_option,
    ipopt_options,
)
from .progress import Iteration, Progress
from .result import Result, Start, is_result, is_start
from .shift import shifted_start
from .values import check_order, check_range, describe, vector

ERROR_INPUT = -1003
"""NAME_ERROR_INPUT: the C driver refused a non-finite or out-of-range number."""


class Solver(Guesses):
    """A compiled solver handle. Handles are independent: one per thread is safe.

    ``solve(params=..., guess=..., options=...)`` never rebuilds anything: parameters, bounds
    and Ipopt options are runtime inputs of the generated C, and so is the mesh
    (``with_mesh``): ``layout`` is the effective layout at this solver's mesh (absgen.runtime.mesh).
    """

    def __init__(self, ffi: Any, lib: Any, layout: dict[str, Any], prefix: str,
                 intervals: int | None = None, fractions: Any = None) -> None:
        """A handle at the build's mesh (``layout`` is the folder's layout.json), or at
        ``intervals`` / ``fractions`` (absgen.runtime.mesh rules; None: the build's m, uniform)."""
        check_compiled_layout(lib, layout, prefix)
        self._build_layout = layout
        self._ffi = ffi
        self._lib = lib
        self._prefix = prefix
        self._fn = {name: getattr(lib, f"{prefix}_{name}") for name in _C_FUNCTIONS}
        if intervals is None and fractions is None:
            self.layout = {**layout, "intervals": _mesh.build_intervals(layout)}
            handle = self._fn["create"]()
        else:
            self.layout = _mesh.layout_at_mesh(layout, intervals, fractions)
            mesh = self.layout.get("mesh")
            buffer = ffi.NULL if mesh is None else ffi.new("double[]", mesh)
            handle = self._fn["create_mesh"](self.layout["intervals"], buffer)
        if handle == ffi.NULL:
            raise MemoryError(f"{prefix}_create failed: out of memory")
        self._handle = ffi.gc(handle, self._fn["free"])
        self._check_mesh_sizes()
        self._stats_type = f"{prefix}_stats *"
        self._g_bounds = constraint_bounds(self.layout)
        self._terms_buffers = None

    @property
    def name(self) -> str:
        return self.layout["name"]

    @property
    def tuning(self) -> Any:
        """The process tuning in effect (absgen.runtime.tuning.Tuning: BLAS threads, malloc settings and
        what the environment set instead), or None before the process's first solve."""
        return _tuning.process_tuning()

    def with_mesh(self, intervals: int | None = None, fractions: Any = None) -> Solver:
        """A new Solver on the same compiled library at ``intervals`` mesh intervals (None: this
        solver's) with per-interval duration ``fractions`` (None: uniform; else m numbers > 0
        summing to 1, interval k lasting h·m·f_k). No rebuild; this solver is untouched. A
        uniform mesh of m intervals is exactly the NLP of a build with m intervals."""
        m = self.intervals if intervals is None else _mesh.check_intervals(intervals, self._build_layout)
        if fractions is None and m == _mesh.build_intervals(self._build_layout):
            return Solver(self._ffi, self._lib, self._build_layout, self._prefix)
        check_solve_memory(_mesh.layout_at_mesh(self._build_layout, m, fractions))  # checks fractions too
        return Solver(self._ffi, self._lib, self._build_layout, self._prefix, m, fractions)

    @property
    def intervals(self) -> int:
        """Mesh intervals m (N = m·stride + 1 points)."""
        return int(self._fn["intervals"](self._handle))

    @property
    def mesh(self) -> np.ndarray:
        """Duration fractions of the intervals (m; uniform 1/m when the mesh is uniform)."""
        return _mesh.fractions_of(self.layout)

    def _check_mesh_sizes(self) -> None:
        """The compiled handle's sizes must equal the effective layout's (both follow the same
        placement rules), and nnz_hess_distinct is filled from the compiled structure when the
        mesh is not the build's."""
        lay = self.layout
        compiled = {"N": self._fn["nodes"](self._handle), "n_x": self._fn["nx"](self._handle),
                    "n_g": self._fn["ng"](self._handle), "nnz_jac": self._fn["nnz_jac"](self._handle),
                    "nnz_hess": self._fn["nnz_hess"](self._handle)}
        for key, value in compiled.items():
            if lay[key] != value:
                raise DamagedFolderError(f"{self._prefix}: {key} at {lay.get('intervals')} intervals is "
                                         f"{value} in the compiled module but {lay[key]} by layout.json's "
                                         "placement rules; rebuild the folder")
        if lay.get("nnz_hess_distinct") is None:
            rows, cols = self._structure("hessian_structure", lay["nnz_hess"])
            keys = np.sort(rows.astype(np.int64) * lay["n_x"] + cols)  # a sort: 30x faster than numpy.unique at 10^6
            lay["nnz_hess_distinct"] = int(keys.size and 1 + np.count_nonzero(np.diff(keys)))

    @property
    def formulation(self) -> str:
        return self.layout["formulation"]

    def default_params(self) -> dict[str, np.ndarray]:
        """Parameter values from the model file, by name."""
        return {b["name"]: np.array(b["default"], dtype=float) for b in self.layout["params"]}

    def param_vector(self, params: Mapping[str, Any] | None = None) -> np.ndarray:
        """The full parameter vector: defaults overridden by ``params`` (name → value), each value
        real, finite, of the parameter's size and inside its range (layout.json)."""
        if params is not None and not isinstance(params, Mapping):
            raise TypeError(f"params: expected a mapping of parameter name to value, e.g. "
                            f"{{'h': 0.05}}, got {describe(params)}")
        values = self.default_params()
        blocks = {b["name"]: b for b in self.layout["params"]}
        for name, value in (params or {}).items():
            if not isinstance(name, str):
                raise TypeError(f"params: keys must be parameter names (str), got {describe(name)}")
            if name not in values:
                raise KeyError(f"unknown parameter {name!r} (allowed: {', '.join(values)})")
            arr = vector(value, values[name].size, f"params[{name!r}]")
            check_range(name, arr, blocks[name])
            values[name] = arr
        return np.concatenate([values[b["name"]] for b in self.layout["params"]])

    def default_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) of the whole decision vector from the model file."""
        N = self.layout["N"]
        lower = bounds_array(self.layout["bounds"]["lower"], -1.0)
        upper = bounds_array(self.layout["bounds"]["upper"], 1.0)
        return np.tile(lower, N), np.tile(upper, N)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The handle's current (lbx, ubx)."""
        lbx, ubx = np.zeros(self.layout["n_x"]), np.zeros(self.layout["n_x"])
        self._fn["get_bounds"](self._handle, self._out(lbx), self._out(ubx))
        return lbx, ubx

    def set_bounds(self, lbx: np.ndarray | None = None, ubx: np.ndarray | None = None) -> None:
        """Replace the variable bounds (n_x each, ±inf for unbounded, never NaN, lbx <= ubx);
        None keeps the current ones."""
        n_x = self.layout["n_x"]
        current = self.bounds()
        lo = current[0] if lbx is None else vector(lbx, n_x, "lbx", allow_inf=True, locate=self._x_place)
        hi = current[1] if ubx is None else vector(ubx, n_x, "ubx", allow_inf=True, locate=self._x_place)
        check_order(lo, hi, self._x_place)
        rc = self._fn["set_bounds"](self._handle, self._in(lo), self._in(hi))
        if rc:
            raise ValueError(f"{self._prefix}_set_bounds refused the bounds (code {rc})")

    def solve_many(self, seeds: Iterable[int], params: Mapping[str, Any] | None = None,
                   options: Mapping[str, Any] | None = None,
                   progress: Callable[[Iteration], object] | None = None) -> list[Result]:
        """Solve from ``random_guess(seed)`` for every seed; results sorted best first
        (successful before failed, then by objective). Each result records its seed."""
        results = []
        watch = {"progress": progress} if progress is not None else {}
        for seed in seeds:
            res = self.solve(params=params, guess=self.random_guess(seed, params), options=options, **watch)
            res.seed = int(seed)
            results.append(res)
        return sorted(results, key=lambda r: (not r.success, r.objective))

    def solve(self, params: Mapping[str, Any] | None = None, guess: Any = None,
              options: Mapping[str, Any] | None = None, warm_start: bool | None = None,
              progress: Callable[[Iteration], object] | None = None) -> Result:
        """Solve once.

        guess: None (straight line), a Result of this same problem (warm start from its primal
        and dual solution unless warm_start=False; by default the policy of absgen.runtime.warm:
        a spatial model whose parameters differ from the result's tries the multipliers briefly,
        then x alone, then the straight line; every solve counted in the Result), a Start from
        ``guess_from`` (another formulation's result carried over) or ``shifted``, a dict of
        per-node blocks (others from the straight line), or a full x vector (n_x). options: Ipopt
        options (name → str, int, float or bool; True/False mean "yes"/"no"), checked against the
        linked Ipopt's own option list, over the task's own (layout "ipopt": the model file's
        task.ipopt, and on a cold start of a spatial model the adaptive barrier, SPATIAL_OPTIONS)
        over DEFAULT_OPTIONS. progress: called with an ``Iteration`` after every Ipopt iteration
        (iteration 0 too); returning False stops the solve (status User_Requested_Stop); an
        exception raised in it stops the solve and is re-raised here. The first solve of the
        process tunes it unless ABSGEN_TUNE=0 (absgen.runtime.tuning: one BLAS thread, glibc
        malloc keeping MUMPS's work arrays; ``tuning`` says what was done).
        """
        _tuning.ensure_tuned()
        if warm_start not in (None, True, False):
            raise TypeError(f"warm_start: expected None, True or False, got {describe(warm_start)}")
        if progress is not None and not callable(progress):
            raise TypeError(f"progress: expected a callable taking an Iteration, got {describe(progress)}")
        p = self.param_vector(params)
        x0, lam_g0, lam_x0 = self._start(guess, p, warm_start)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options: expected a mapping of Ipopt option name to value, e.g. "
                            f"{{'max_iter': 100}}, got {describe(options)}")
        asked = {**self.task_options(), **(options or {})}
        self._checked_options(asked)  # refused here, before a warm start's budget reads max_iter
        start = _warm.start_options(self._cold_options(), self._warm_options(), guess, p, lam_g0 is not None)
        limit = _warm.max_iter_of({**start, **asked})
        dual = _warm.dual_first(self.layout, self._warm_options(), guess, p, warm_start, limit)  # a spatial
        tried = None if dual is None else self._run(  # neighbour's multipliers, briefly, before x alone
            x0, *self._multipliers(guess), p, {**dual, **asked, "max_iter": _warm.DUAL_BUDGET}, progress)
        if tried is not None and tried.success:
            return tried
        limit -= 0 if tried is None else tried.iterations
        budget = _warm.fallback_budget(guess, p, warm_start, limit)
        first = self._run(x0, lam_g0, lam_x0, p, {**start, **asked, "max_iter": budget or limit}, progress)
        first = first if tried is None else _warm.combined(tried, first)
        if budget is None or first.status != _warm.MAX_ITERATIONS_EXCEEDED:
            return first
        again = self._run(self._straight_line(p), None, None, p,
                          {**self._cold_options(), **asked, "max_iter": limit - budget}, progress)
        return _warm.combined(first, again)

    def _run(self, x0: np.ndarray, lam_g0: np.ndarray | None, lam_x0: np.ndarray | None, p: np.ndarray,
             options: Mapping[str, Any], progress: Callable[[Iteration], object] | None) -> Result:
        """One Ipopt solve from (x0, multipliers) with ``options`` over DEFAULT_OPTIONS."""
        self._set_options(self._checked_options({**DEFAULT_OPTIONS, **options}))
        self._set_params(p)
        with Progress(self, progress) as watch:
            self._fn["solve"](self._handle, self._in(x0), self._in(lam_g0), self._in(lam_x0))
        watch.reraise()
        return self._result(p, iterated=watch.reported > 0)

    def _warm_options(self) -> dict[str, Any]:
        """Defaults of a start with multipliers: layout "ipopt" "warm_start" (the model's barrier and
        WARM_START_OPTIONS, as in the C driver; before that entry: cold-start ones and those)."""
        entry = self.layout.get("ipopt", {}).get("warm_start")
        if entry is None:
            return {**self._cold_options(), **WARM_START_OPTIONS}
        return {o["name"]: o["value"] for o in entry}

    def _cold_options(self) -> dict[str, Any]:
        """Defaults of a start without multipliers: layout "ipopt" "cold_start" (SPATIAL_OPTIONS for a
        spatial model unless its task sets them; a layout before that entry: by dimension)."""
        if "ipopt" not in self.layout:
            return dict(SPATIAL_OPTIONS) if self.layout.get("dimension") == 3 else {}
        return {o["name"]: o["value"] for o in self.layout["ipopt"]["cold_start"]}

    def task_options(self) -> dict[str, Any]:
        """The Ipopt options every solve starts from (the model file's task.ipopt; layout
        "ipopt" "task"), under the ones a caller gives."""
        return {o["name"]: o["value"] for o in self.layout.get("ipopt", {}).get("task", [])}

    def guess_from(self, result: Any) -> Start:
        """Carry a solution of another formulation of the same model and task over to this one.

        x: q, v and a are mapped through joint coordinates, the common ground of both
        formulations: the source's compiled ``joints_of_q`` (``result.solver``), then this
        solver's ``q_of_joints``, rates and accelerations through their Jacobians (exact for
        the planar maps, which are linear; in space without the curvature J̇ θ̇, see
        ``_mapped_kinematics``); u, s and contact variables are copied block by block when
        both have the block with the same name and entry names; constraint torques Tc
        (absolute only) are the least-squares balance of each point's dynamics rows at the
        carried values (seed eq. 3.3), within their bounds; other blocks start at zero.
        Multipliers: every constraint block present in both with the same name and size
        carries over; "defect" (rows in coordinates) and "dynamics" (rows in generalised
        forces) are transformed with the coordinate map so that λᵀg is unchanged; joint
        ranges, range_of_motion rows in the absolute formulation and bounds on q in the
        relative one, move between lam_g and lam_x; other blocks found in one formulation
        only are reset to zero. Bound multipliers of copied blocks carry over, other ones of
        q, v, a are reset. Start.carried and Start.reset list the names. On the examples
        every carried multiplier is the one the other formulation converges to
        (tests/test_solve.py), so a warm start from it takes a few iterations.
        """
        if not is_result(result) and not is_start(result):
            raise TypeError(f"guess_from: expected a Result, got {describe(result)}")
        source = getattr(result, "solver", None)
        if source is None and signature(result.layout) == signature(self.layout):
            source = self
        if source is None:
            raise ValueError("guess_from: this result has no solver to map its q to joint "
                             "coordinates (a loaded result does not carry one): load it with "
                             "Result.load(path, solver=absgen.load(FOLDER)) or set result.solver")
        return carry_over(result.layout, self, result.x, result.lam_g, result.lam_x, source)

    def shifted(self, result: Any, intervals: int = 1) -> Start:
        """A solution of this problem moved ``intervals`` intervals forward, the last points
        held (absgen.runtime.shift): the receding-horizon guess once a controller has applied
        that much of it. Solve the next problem from it (``guess=solver.shifted(res)``, with
        q_init and v_init at the new start); it is a neighbour's start, so a spatial model
        keeps its x only (primal_only_warm_start)."""
        if not is_result(result) and not is_start(result):
            raise TypeError(f"shifted: expected a Result, got {describe(result)}")
        self._check_same_problem(result)
        return shifted_start(self.layout, result.x, result.lam_g, result.lam_x, intervals, self)

    # ---------------------------------------------------------------- internals

    def _set_params(self, p: np.ndarray) -> None:
        if rc := self._fn["set_params"](self._handle, self._in(vector(p, self.layout["n_p"], "params"))):
            raise ValueError(f"{self._prefix}_set_params refused the parameters (code {rc}): "
                             "a value outside its range (see layout.json)")

    def _x_place(self, i: int) -> str:
        """Where index i of x falls: node, block and entry name."""
        return x_place(self.layout, i)

    def _g_place(self, i: int) -> str:
        """Which constraint block and instance row i of g belongs to."""
        for c in self.layout["constraints"]:
            if c["offset"] <= i < c["offset"] + c["count"] * c["rows"]:
                k, r = divmod(i - c["offset"], c["rows"])
                return f"block {c['name']!r}, instance {k}, row {r}"
        return "outside every block"

    def _start(self, guess: Any, p: np.ndarray, warm_start: bool | None
               ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(x0, lam_g0, lam_x0) of ``solve``'s guess under the parameter vector ``p``; the
        multipliers are None unless a Result or Start warm-starts the solve."""
        n_x = self.layout["n_x"]
        if is_result(guess) or is_start(guess):
            self._check_same_problem(guess)
            x = vector(guess.x, n_x, "guess.x", locate=self._x_place)
            if not _warm.keeps_multipliers(self.layout, guess, p, warm_start):
                return x, None, None
            return (x, *self._multipliers(guess))
        if guess is None:
            return self._straight_line(p), None, None
        if isinstance(guess, Mapping):
            return self._guess_from_blocks(guess, p), None, None
        return vector(guess, n_x, "guess", locate=self._x_place), None, None

    def _multipliers(self, guess: Any) -> tuple[np.ndarray, np.ndarray]:
        """(lam_g, lam_x) of a Result or Start guess, checked."""
        return (vector(guess.lam_g, self.layout["n_g"], "guess.lam_g", locate=self._g_place),
                vector(guess.lam_x, self.layout["n_x"], "guess.lam_x", locate=self._x_place))

    def _check_same_problem(self, guess: Any) -> None:
        """A Result (or Start) must come from this very problem for its vectors to mean anything."""
        layout = getattr(guess, "layout", None)
        if not isinstance(layout, Mapping) or signature(layout) != signature(self.layout):
            given = problem_text(layout) if isinstance(layout, Mapping) else "no layout"
            hint = ("carry it over with solver.guess_from(result) (or result.to(solver))"
                    if isinstance(layout, Mapping) and carry_over_problem(layout, self.layout) is None
                    else "it cannot be carried over; pass guess=None or a dict of per-node blocks")
            raise ValueError(f"guess: this result belongs to another problem ({given}); this solver "
                             f"solves {problem_text(self.layout)}: {hint}")

    def _checked_options(self, options: Mapping[Any, Any]) -> list[tuple[str, str, Any]]:
        """(name, kind, value) with kind "str", "int" or "num", each checked against the linked
        Ipopt's option list (when it could be read) so that Ipopt itself never sees a bad one."""
        table = ipopt_options(self)
        return [checked_option(key, value, table) for key, value in options.items()]

    def _set_options(self, options: list[tuple[str, str, Any]]) -> None:
        self._fn["clear_options"](self._handle)
        setters = {"str": "set_option_str", "int": "set_option_int", "num": "set_option_num"}
        for key, kind, value in options:
            arg = value.encode() if kind == "str" else value
            if self._fn[setters[kind]](self._handle, key.encode(), arg) != 0:
                raise MemoryError("out of memory while storing Ipopt options")

    def _result(self, p: np.ndarray, iterated: bool) -> Result:
        """The handle's solution and statistics. g is the C driver's own g at the returned x (its
        solve's last evaluation there, NAME_get_solution), so it is not evaluated again here;
        constr_viol is recomputed from it, the objective only when Ipopt never evaluated f;
        dual_inf NaN unless an iteration ran."""
        lay = self.layout
        x, lam_x = np.zeros(lay["n_x"]), np.zeros(lay["n_x"])
        g, lam_g = np.zeros(lay["n_g"]), np.zeros(lay["n_g"])
        self._fn["get_solution"](self._handle, self._out(x), self._out(g), self._out(lam_g), self._out(lam_x))
        st = self._ffi.new(self._stats_type)
        self._fn["get_stats"](self._handle, st)
        status_name = self._ffi.string(self._fn["status_string"](st.status)).decode()
        if status_name == "Invalid_Option_Name_Or_Value":
            raise ValueError("Ipopt rejected an option name or value (its message is printed above)")
        if status_name == "Invalid_Option":
            raise ValueError("Ipopt rejected an option value when the solve started, e.g. a "
                             "linear_solver this Ipopt was not built with (the casadi wheel has mumps)")
        if st.status == ERROR_INPUT:
            raise ValueError(f"{self._prefix}_solve refused a non-finite start or multiplier")
        evaluations = {k: int(getattr(st, f"n_eval_{k}")) for k in ("f", "grad_f", "g", "jac_g", "h")}
        ok = bool(np.isfinite(x).all()) and not np.isnan(g).any()  # C: g(x) at x, NaN if not evaluable
        if evaluations["f"] > 0:
            objective = float(st.objective)
        else:  # Ipopt never evaluated f (it stopped before its first iteration)
            f, _, evaluated = self._evaluate(x) if ok else (math.nan, g, False)
            objective = f if evaluated else math.nan
        return Result(
            layout=lay, x=x, g=g, lam_g=lam_g, lam_x=lam_x, params=p, status=int(st.status),
            status_name=status_name, iterations=int(st.iterations), objective=objective,
            constr_viol=violation(x, g, self.bounds(), self._g_bounds) if ok else math.nan,
            dual_inf=float(st.dual_inf) if iterated else math.nan,
            solve_time=float(st.solve_time), eval_time=float(st.eval_time), evaluations=evaluations,
            solver=self,
        )

    def refine(self, result: Any = None, tol: float = 1e-3, **kwargs: Any) -> Any:
        """Mesh refinement of ``result`` (None: solve first): audit, split the failing intervals,
        solve again from the interpolated result, until the audit passes at position tolerance
        ``tol`` or a limit is hit; a ``RefineReport`` (``absgen.nlp.refine.refine``, whose keywords
        ``energy_tolerance``, ``rounds``, ``max_intervals``, ``pieces``, ``neighbours``, ``uniform``, ``params``,
        ``options``, ``progress``, ``on_round`` pass through). Needs absgen itself installed."""
        try:
            from absgen.nlp.refine import refine
        except ImportError as exc:
            raise ImportError("Solver.refine needs the absgen package (pip install absgen); a "
                              "generated folder alone cannot refine") from exc
        return refine(self, result, tol, **kwargs)




_C_FUNCTIONS = ("create", "create_mesh", "intervals", "nodes", "nx", "ng", "nnz_jac", "nnz_hess", "free", "set_params", "set_bounds", "get_bounds", "set_option_str",
                "set_option_int", "set_option_num", "clear_options", "set_progress", "solve",
                "get_solution", "get_stats", "status_string", "eval", "kinematics",
                "q_of_joints", "joints_of_q", "joint_jacobian", "dynamics_terms",
                "jacobian_structure", "hessian_structure", "eval_jacobian", "eval_hessian")


_LOADED: dict[str, str] = {}
"""Folder → build key of every generated folder this process has loaded."""


def load(path: str | Path) -> Solver:
    """A solver handle for the generated folder ``path`` (e.g. ``generated/pendulum4``).

    The folder is checked first (``verify_folder``). Each folder is imported under a name of
    its own, so folders with the same model name (an absolute and a relative build, say) can be
    loaded side by side in one process.
    """
    import importlib.util

    folder = Path(path).resolve()
    if not (folder / "layout.json").exists():
        raise FileNotFoundError(f"{folder} is not a generated absgen folder (no layout.json); "
                                "build one with `absgen build MODEL.yaml`")
    verify_folder(folder)
    stamp = (folder / BUILD_RECORD).read_bytes()
    key = hashlib.sha256(str(folder).encode() + stamp).hexdigest()[:12]
    if _LOADED.setdefault(str(folder), key) != key:
        # the dynamic loader would hand back the old build's code for the same file path
        raise RuntimeError(f"{folder} was rebuilt after this process loaded it; the new build "
                           "can only be loaded in a new process (or build to another folder)")
    module_name = f"_absgen_generated_{key}"
    module = sys.modules.get(module_name)
    if module is None:
        spec = importlib.util.spec_from_file_location(
            module_name, folder / "__init__.py", submodule_search_locations=[str(folder)])
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import {folder}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[module_name]
            raise
    return module.solver(_verified=True)  # checked above, before its code was imported
