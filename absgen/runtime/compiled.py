"""The compiled functions of a solver folder, from Python: the NLP's f, g, Jacobian and Hessian at
any x, the body kinematics, the joint-space maps and the dynamics terms, each input checked and
each output a numpy array.

``CompiledFunctions`` is the part of :class:`~.solver.Solver` that only reads a handle: it needs
the attributes a Solver sets up (``layout``, ``_ffi``, ``_fn``, ``_handle``, ``_prefix``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .values import real_array, vector

if TYPE_CHECKING:
    from .solver import Solver


class CompiledFunctions:
    """Evaluations through the compiled C of one handle (mixed into Solver)."""

    layout: dict[str, Any]
    _ffi: Any
    _fn: dict[str, Any]
    _handle: Any
    _prefix: str
    _terms_buffers: _TermsBuffers | None

    def evaluate(self, x: np.ndarray, params: Mapping[str, Any] | None = None) -> tuple[float, np.ndarray]:
        """Objective and constraint values (f, g) of the generated NLP at ``x``."""
        self._set_params(self.param_vector(params))
        x = vector(x, self.layout["n_x"], "x", locate=self._x_place)
        f, g, ok = self._evaluate(x)
        if not ok:
            raise RuntimeError("evaluation of the NLP functions failed")
        return f, g

    def _evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray, bool]:
        """(f, g, ok) at ``x`` with the handle's parameters; x is not checked (internal use)."""
        f = self._ffi.new("double *")
        g = np.zeros(self.layout["n_g"])
        ok = self._fn["eval"](self._handle, self._in(np.ascontiguousarray(x, dtype=float)), f, self._out(g)) == 0
        return float(f[0]), g, ok

    def jacobian(self, x: np.ndarray, params: Mapping[str, Any] | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The constraint Jacobian at ``x`` as the triplets Ipopt receives: (rows, cols, values)."""
        rows, cols = self._structure("jacobian_structure", self.layout["nnz_jac"])
        values = np.zeros(self.layout["nnz_jac"])
        self._set_params(self.param_vector(params))
        x = vector(x, self.layout["n_x"], "x", locate=self._x_place)
        if self._fn["eval_jacobian"](self._handle, self._in(x), self._out(values)):
            raise RuntimeError("evaluation of the constraint Jacobian failed")
        return rows, cols, values

    def hessian(self, x: np.ndarray, lam_g: np.ndarray, sigma: float = 1.0,
                params: Mapping[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lower triangle of σ∇²f + Σ λ_i ∇²g_i at ``x`` as Ipopt receives it: (rows, cols, values).
        Entries may repeat (neighbouring blocks); they add up."""
        rows, cols = self._structure("hessian_structure", self.layout["nnz_hess"])
        values = np.zeros(self.layout["nnz_hess"])
        self._set_params(self.param_vector(params))
        x = vector(x, self.layout["n_x"], "x", locate=self._x_place)
        lam = vector(lam_g, self.layout["n_g"], "lam_g", locate=self._g_place)
        sig = float(vector(sigma, 1, "sigma")[0])
        rc = self._fn["eval_hessian"](self._handle, self._in(x), sig, self._in(lam), self._out(values))
        if rc:
            raise RuntimeError("evaluation of the Lagrangian Hessian failed")
        return rows, cols, values

    def kinematics(self, q: np.ndarray) -> np.ndarray:
        """World (x, z) of every body's origin and tip for each row of ``q``: (rows × 2·nb × 2);
        (x, y, z), (rows × 2·nb × 3), for a spatial model (layout ``dimension`` 3)."""
        rows = self._rows(q, self.layout["nq"], "q")
        n_points = 2 * len(self.layout["bodies"])
        dim = int(self.layout.get("dimension", 2))
        out = np.zeros((rows.shape[0], n_points, dim))
        buf = np.zeros(dim * n_points)
        for i, row in enumerate(rows):
            self._fn["kinematics"](self._handle, self._in(row), self._out(buf))
            out[i] = buf.reshape(n_points, dim)
        return out

    def q_of_joints(self, joints: Any, joint_rates: Any = None) -> Any:
        """The formulation's q (and v = J · joint_rates, when rates are given) of joint
        coordinates, through the compiled ``<name>_q_of_joints``. joints: (nj,) or (rows × nj);
        returns q of the same leading shape with nq columns, or (q, v)."""
        return self._map("q_of_joints", joints, joint_rates, self.layout["nj"], self.layout["nq"],
                         ("joints", "joint_rates"))

    def joints_of_q(self, q: Any, v: Any = None) -> Any:
        """Joint coordinates (and their rates, when v is given) of the formulation's q, through
        the compiled ``<name>_joints_of_q``. q: (nq,) or (rows × nq); returns joints, or
        (joints, joint_rates)."""
        return self._map("joints_of_q", q, v, self.layout["nq"], self.layout["nj"], ("q", "v"))

    def joint_jacobian(self, joints: Any) -> np.ndarray:
        """J = ∂q/∂joints (nq × nj) at joint coordinates ``joints`` (nj,), or (rows × nq × nj)
        for (rows × nj), through the compiled ``<name>_joint_jacobian``."""
        nq, nj = self.layout["nq"], self.layout["nj"]
        rows = self._rows(joints, nj, "joints")
        out = np.zeros((rows.shape[0], nq, nj))
        buf = np.zeros(nq * nj)
        for i, row in enumerate(rows):
            if self._fn["joint_jacobian"](self._handle, self._in(row), self._out(buf)):
                raise RuntimeError(f"{self._prefix}_joint_jacobian failed")
            out[i] = buf.reshape(nj, nq).T  # CasADi writes dense matrices column by column
        return out if np.ndim(joints) == 2 else out[0]

    def dynamics_terms(self, q: Any, v: Any) -> dict[str, Any]:
        """The terms of M(q) q̈ + C(q, q̇) q̇ + G(q) = B u + J_Lᵀ λ + J_cᵀ T_c at one state, through
        the compiled ``<name>_dynamics_terms`` (no casadi): q, v (nq,) → named arrays "M" (nq × nq),
        "h" = C q̇ + G (nq,), "B" (nq × nu), "JL" (nl × nq, the contact points' world Jacobian,
        nl = dimension · contacts), "Jc" (nc × nq), "Jc_dot_v" = J̇_c q̇ (nc,), "phi" = φ(q)
        (nc,), and the floats "kinetic" and "potential" (J). Rows of q and v ((rows × nq) each)
        give arrays with a leading rows axis (floats become (rows,) arrays)."""
        nq = self.layout["nq"]
        rows_q, rows_v = self._rows(q, nq, "q"), self._rows(v, nq, "v")
        if rows_q.shape != rows_v.shape:
            raise ValueError(f"v: expected the shape of q, {np.shape(q)}, got {np.shape(v)}")
        terms = [self._terms_unchecked(a, b) for a, b in zip(rows_q, rows_v)]
        if np.ndim(q) == 1:
            return terms[0]
        return {key: np.array([t[key] for t in terms]) for key in terms[0]}

    def _terms_unchecked(self, q: np.ndarray, v: np.ndarray) -> dict[str, Any]:
        """``dynamics_terms`` of one state, q and v float64 (nq,) arrays, unchecked: the audit's
        inner loop calls this at every integrator stage, so the buffers are made once per handle."""
        if self._terms_buffers is None:
            self._terms_buffers = _TermsBuffers(self)
        return self._terms_buffers.call(q, v)

    def _map(self, fn: str, a: Any, b: Any, n_in: int, n_out: int, names: tuple[str, str]) -> Any:
        """Rows of (a, b) through the two-input, two-output compiled map ``fn``."""
        rows_a = self._rows(a, n_in, names[0])
        rows_b = None if b is None else self._rows(b, n_in, names[1])
        if rows_b is not None and rows_b.shape != rows_a.shape:
            raise ValueError(f"{names[1]}: expected the shape of {names[0]}, {np.shape(a)}, got {np.shape(b)}")
        out_a, out_b = np.zeros((rows_a.shape[0], n_out)), np.zeros((rows_a.shape[0], n_out))
        for i, row in enumerate(rows_a):
            rate = None if rows_b is None else rows_b[i]
            if self._fn[fn](self._handle, self._in(row), self._in(rate), self._out(out_a[i]),
                            self._out(out_b[i]) if rows_b is not None else self._ffi.NULL):
                raise RuntimeError(f"{self._prefix}_{fn} failed")
        if np.ndim(a) == 1:
            out_a, out_b = out_a[0], out_b[0]
        return out_a if rows_b is None else (out_a, out_b)

    def _rows(self, value: Any, size: int, what: str) -> np.ndarray:
        """``value`` as checked, finite rows of ``size`` entries: (size,) → (1 × size)."""
        arr = real_array(value, what)
        if arr.ndim not in (1, 2) or arr.shape[-1] != size:
            raise ValueError(f"{what}: expected shape (rows, {size}) or ({size},), got {arr.shape}")
        rows = np.ascontiguousarray(np.atleast_2d(arr), dtype=float)
        for i, row in enumerate(rows):
            vector(row, size, f"{what}[{i}]" if arr.ndim == 2 else what)
        return rows

    def _structure(self, which: str, nnz: int) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = np.zeros(nnz, dtype=np.intc), np.zeros(nnz, dtype=np.intc)
        self._fn[which](self._handle, self._ffi.from_buffer("int[]", rows, require_writable=True),
                        self._ffi.from_buffer("int[]", cols, require_writable=True))
        return rows.astype(int), cols.astype(int)

    def _in(self, array: np.ndarray | None) -> Any:
        """A checked float64 array as a C pointer (NULL for None); the cdata keeps it alive."""
        if array is None:
            return self._ffi.NULL
        return self._ffi.from_buffer("double[]", array)

    def _out(self, array: np.ndarray) -> Any:
        return self._ffi.from_buffer("double[]", array, require_writable=True)



class _TermsBuffers:
    """Input and output arrays of one handle's ``<name>_dynamics_terms``, with their C pointers."""

    def __init__(self, solver: Solver) -> None:
        lay = solver.layout
        nq, nu, nc = lay["nq"], lay["nu"], lay["nc"]
        nl = len(lay.get("contacts", ())) * int(lay.get("dimension", 2))
        self._shapes = {"M": (nq, nq), "h": (nq,), "B": (nq, nu), "JL": (nl, nq), "Jc": (nc, nq),
                        "Jc_dot_v": (nc,), "phi": (nc,), "energy": (2,)}
        self._solver = solver
        self._q, self._v = np.zeros(nq), np.zeros(nq)
        # + 1: never an empty buffer (cffi needs an address even for a 0-row Jacobian)
        self._out = {key: np.zeros(int(np.prod(shape)) + 1) for key, shape in self._shapes.items()}
        self._args = [solver._handle, solver._in(self._q), solver._in(self._v),
                      *(solver._out(buf) for buf in self._out.values())]

    def call(self, q: np.ndarray, v: np.ndarray) -> dict[str, Any]:
        self._q[:], self._v[:] = q, v
        if self._solver._fn["dynamics_terms"](*self._args):
            raise RuntimeError(f"{self._solver._prefix}_dynamics_terms failed")
        terms: dict[str, Any] = {}
        for key, shape in self._shapes.items():
            flat = self._out[key][:-1].copy()
            # CasADi writes dense matrices column by column
            terms[key] = flat.reshape(shape[::-1]).T if len(shape) == 2 else flat
        energy = terms.pop("energy")
        terms["kinetic"], terms["potential"] = float(energy[0]), float(energy[1])
        return terms
