"""Ipopt options: absgen's defaults, the linked Ipopt's own option table (read once from its
documentation), and the check every option meets before Ipopt sees it (name, type, range).
"""

from __future__ import annotations

import difflib
import math
import os
import re
import sys
import tempfile
import threading
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from .values import describe

if TYPE_CHECKING:
    from .solver import Solver


DEFAULT_OPTIONS: dict[str, Any] = {"print_level": 0, "sb": "yes"}
"""Ipopt options applied unless the caller overrides them: quiet by default."""


WARM_START_OPTIONS: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}
"""Ipopt options for a start from the primal and dual solution of this same problem (a Result
solved with the same parameters, or a Start carried over from another formulation): pushes of
1e-9 keep it where it is, so it converges in a few iterations."""


NEIGHBOUR_WARM_START_OPTIONS: dict[str, Any] = {**WARM_START_OPTIONS, **dict.fromkeys(
    ("warm_start_bound_push", "warm_start_slack_bound_push", "warm_start_mult_bound_push"), 1e-3)}
"""Ipopt options for a start from the primal and dual solution of a neighbouring problem (a Result
solved with other parameters) of a planar model: pushes of 1e-3, Ipopt's default. Against 1e-9,
the same iterations on the pendulum (6-16 against 46-62 cold for ±1-10 % of its final angle) and
2-4x fewer on the planar legged models after a change of their start height (hop2d 104 against
391 at +1 %, monoped2d 67 against 215), whose start sat a hair from its bounds and crawled
(benchmarks/bench_warm_start.py, docs/benchmarks.md "Warm starts"). A spatial model's neighbour
starts from x alone (primal_only_warm_start)."""


PRIMAL_WARM_START_OPTIONS: dict[str, Any] = {"bound_mult_init_method": "mu-based", "mu_init": 1e-3}
"""Ipopt options, over the cold-start ones, for a start from a solution's x alone (a Result or
Start guess without its multipliers: a spatial neighbour's default, or warm_start=False): the
bound multipliers start as mu_init / slack for mu_init = 1e-3, near the complementarity of a
solution, instead of 1 (Ipopt's default, which the adaptive barrier answers by starting again
far from it). On the monoped's drop test after a change of the drop height: 31-50 iterations
against 39-269 from x with the default multipliers, 79-126 cold (docs/benchmarks.md, "Warm
starts that try the multipliers first")."""


def primal_only_warm_start(layout: Mapping[str, Any], same_params: bool) -> bool:
    """Whether a warm start from a Result keeps only its x (Ipopt then starts as from any guess):
    for a spatial model (dimension 3) whose parameters changed. Its contact problems made the
    multipliers of a neighbouring problem a trap: from the drop test's solution, a 1-10 % change
    of the drop height took 5-728 iterations with them, erratically (225 at +10 %, 456 at -1 %,
    one failure), against 69-114 cold, and 25-52 from x alone, never more than cold
    (docs/benchmarks.md, "Warm starts"). With the same parameters the multipliers are the ones
    the solve converges to, and are kept. A default warm start from a Result tries the
    neighbour's multipliers for a few iterations before this x-alone start (runtime.warm.dual_first)."""
    return layout.get("dimension") == 3 and not same_params


SPATIAL_OPTIONS: dict[str, Any] = {"mu_strategy": "adaptive"}
"""Ipopt options of a cold start of a spatial model (layout dimension 3), under the task's and the
caller's. absgen.nlp.layout records them in layout.json "ipopt" "cold_start", which the C driver and
this module apply; this constant is read directly only for a layout without that entry. Ipopt's
default monotone barrier took 1331 iterations (absolute) or failed in restoration (relative) on
the spatial monoped's drop test from the straight-line guess; the adaptive barrier update takes
about 100 in either (docs/benchmarks.md, "Spatial monoped"). 2D models keep the monotone
default, on which their recorded results rest."""


PENALTY_ONLY_OPTIONS: dict[str, Any] = {"min_hessian_perturbation": 1e-4}
"""Ipopt options, over SPATIAL_OPTIONS, of every start (layout.json "ipopt" "cold_start" and
"warm_start", absgen.nlp.layout.ipopt_entry) of a spatial model whose task's objective is its
contact penalties alone (effort and time weights 0: the drop tests). Such an optimum
is degenerate: every landing without contact penalty scores 0, so the Hessian of the Lagrangian
is singular along a manifold of optima, Ipopt's inertia correction δ_w decays to its floor
(min_hessian_perturbation, Ipopt's default 1e-20) and the steps along the flat directions blow
up: the relative monoped from the straight line reached the clean landing at iteration 154 and
wandered on until Restoration_Failed at 1,172. A floor of 1e-4 on δ_w acts as a proximal term on
those steps. On the drop tests (docs/benchmarks.md, "A floor on the Hessian's regularisation,
and the final roll in relative coordinates"): relative monoped from the straight line 228 → 116
iterations, seeds 0-9 10/10 either way with median 266 → 190 iterations and every one
Solve_Succeeded (two Solved_To_Acceptable_Level without it); absolute monoped 8/10 either way
(128 → 116 from the straight line). 1e-3 lost seeds (absolute 5/10); 1e-5 and 1e-6 converged
as often on the NLP before the final roll rows, with less saved from the straight line
(absolute 120 and 125). On warm starts too: after a 1-10 % change of the drop height the default warm start
took 0.05-0.36x the cold iterations (absolute) with the floor on both starts, 0.10-0.55x with it
on cold starts only, and the relative one 0.33-0.75x, never more than cold, against up to 1.38x
without the floor (with runtime.warm.DUAL_OPTIONS since: absolute 0.06-0.08x, relative
0.05-0.18x but 0.93x after -10 %). Not for an objective with an effort or time term, whose optimum is
isolated: on the ball pendulum's swing-up (effort only) the same floor took the straight line from 38 to 787
iterations (absolute) and 33 to 165 (relative), and seeds from 10/10 to 6/10 in both."""


def penalty_only(task: Any) -> bool:
    """Whether a task's objective is its contact penalties alone (effort and time weights 0), the
    degenerate optimum PENALTY_ONLY_OPTIONS is for. Read from the model file's weights at build
    time (layout.json): a solve that sets effort_weight or time_weight at run time keeps the floor
    unless its options set min_hessian_perturbation back to 1e-20."""
    return float(task.effort_weight) == 0.0 and float(task.time_weight) == 0.0


_OPTION_TABLES: dict[str, dict[str, dict[str, Any]] | None] = {}


_OPTION_LOCK = threading.Lock()


_INT_MAX = 2**31 - 1


def ipopt_options(solver: Solver) -> dict[str, dict[str, Any]] | None:
    """name → {"type": "real" | "integer" | "string", "lower", "upper", strict bounds, "values"}
    of the linked Ipopt, read once per process from its own documentation (printed to a
    temporary file by a throwaway handle, nothing on the console). None if that failed."""
    with _OPTION_LOCK:
        if solver._prefix not in _OPTION_TABLES:
            _OPTION_TABLES[solver._prefix] = _read_option_table(solver)
        return _OPTION_TABLES[solver._prefix]


def _read_option_table(solver: Solver) -> dict[str, dict[str, Any]] | None:
    fn, ffi = solver._fn, solver._ffi
    handle = ffi.gc(fn["create"](), fn["free"])
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "ipopt_options.txt")
        settings = [("print_options_documentation", "yes"), ("print_options_mode", "doxygen"),
                    ("print_advanced_options", "yes"), ("output_file", path), ("sb", "yes")]
        for key, value in settings:
            fn["set_option_str"](handle, key.encode(), value.encode())
        for key, value in (("print_level", 0), ("file_print_level", 3), ("max_iter", 0)):
            fn["set_option_int"](handle, key.encode(), value)
        fn["set_option_num"](handle, b"constr_mult_init_max", 0.0)
        fn["solve"](handle, ffi.NULL, ffi.NULL, ffi.NULL)
        try:
            text = Path(path).read_text(errors="replace")
        except OSError:
            return None
    return option_table(text)


def option_table(documentation: str) -> dict[str, dict[str, Any]] | None:
    """The option table (as _ipopt_options) of an Ipopt's doxygen-formatted option
    documentation, with the options it leaves undocumented; None if it lists too few options
    to be a real documentation (a failed or truncated read)."""
    table = _parse_option_documentation(documentation)
    return {**_UNDOCUMENTED_OPTIONS, **table} if len(table) > 50 else None


_YES_NO = {"type": "string", "values": ["yes", "no"], "lower": None, "upper": None,
           "strict_lower": False, "strict_upper": False}


_UNDOCUMENTED_OPTIONS: dict[str, dict[str, Any]] = {
    "sb": _YES_NO, "suppress_all_output": _YES_NO, "magic_steps": _YES_NO, "wsmp_iterative": _YES_NO,
    "adaptive_mu_safeguard_factor": {"type": "real", "lower": 0.0, "upper": None,
                                     "strict_lower": False, "strict_upper": False},
}
"""Options Ipopt 3.14 registers in its "Undocumented" category, which its documentation (and so
the table read from it) leaves out."""


_RANGE = re.compile(r"valid range for this (real|integer) option is (.*?) and its default")


_BOUND = re.compile(r"^(?:(\S+) (<|&le;) )?[A-Za-z0-9_]+(?: (<|&le;) (\S+))?$")


def _parse_option_documentation(text: str) -> dict[str, dict[str, Any]]:
    """Option entries of Ipopt's doxygen-formatted option documentation."""
    table: dict[str, dict[str, Any]] = {}
    for chunk in text.split("\\anchor OPT_")[1:]:
        name = chunk.split(None, 1)[0]
        entry: dict[str, Any] = {"lower": None, "upper": None, "strict_lower": False, "strict_upper": False}
        kind = re.search(r"for this (real|integer|string) option", chunk)
        if kind is None:
            continue
        entry["type"] = kind.group(1)
        found = _RANGE.search(chunk)
        if found and found.group(2) != "unrestricted":
            bound = _BOUND.match(found.group(2).strip())
            if bound:
                lo, op_lo, op_hi, hi = bound.groups()
                entry.update(lower=_number(lo), upper=_number(hi),
                             strict_lower=op_lo == "<", strict_upper=op_hi == "<")
        if entry["type"] == "string":
            listed = chunk.split("Possible values:", 1)[1] if "Possible values:" in chunk else ""
            inline = listed.split("\n", 1)[0].strip()  # "yes, no" for boolean options
            values = ([v.strip() for v in inline.split(",")] if inline
                      else re.findall(r"^ - ([^:\s]+):", listed, re.MULTILINE))
            entry["values"] = None if not values or "*" in values else [v.lower() for v in values]
        table[name] = entry
    return table


def _number(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def checked_option(key: Any, value: Any, table: Mapping[str, Mapping[str, Any]] | None) -> tuple[str, str, Any]:
    """(key, "str" | "int" | "num", value) for one option, or a TypeError / ValueError saying why not."""
    if not isinstance(key, str):
        raise TypeError(f"options: keys must be Ipopt option names (str), got {describe(key)}")
    if not key or "\0" in key or not key.isascii():
        raise ValueError(f"options: {key!r} is not an Ipopt option name (ASCII, no NUL characters)")
    entry = table.get(key) if table is not None else None
    if table is not None and entry is None:
        close = difflib.get_close_matches(key, list(table), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ValueError(f"option {key!r}: not an option of the linked Ipopt{hint}")
    kind = entry["type"] if entry else None
    if isinstance(value, (bool, np.bool_)):
        if kind not in (None, "string") or (entry and entry.get("values") and "yes" not in entry["values"]):
            raise TypeError(f"option {key!r}: True/False stand for 'yes'/'no', which this "
                            f"{kind} option does not take; got {value!r}")
        value = "yes" if value else "no"
    if isinstance(value, str):
        return key, "str", _checked_string(key, value, entry)
    if not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"option {key!r}: expected a str, int, float or bool, got {describe(value)}")
    if kind == "string":
        raise TypeError(f"option {key!r}: expected a string ({_allowed_text(entry)}), got {describe(value)}")
    as_integer = kind == "integer" or (kind is None and isinstance(value, (int, np.integer)))
    number = _option_number(key, value, as_integer)
    if as_integer:
        if number != math.floor(number) or abs(number) > _INT_MAX:
            raise ValueError(f"option {key!r}: expected an integer (32-bit), got {_option_value_text(value)}")
        _check_option_range(key, number, entry)
        return key, "int", int(number)
    _check_option_range(key, number, entry)
    return key, "num", number


def _option_number(key: str, value: Any, as_integer: bool) -> float:
    """A numeric option value as a finite float, its size checked before the conversion: a
    Python int of any size (10**400 from a model file or --option) is a ValueError naming the
    option, never an OverflowError."""
    if isinstance(value, (int, np.integer)) and abs(int(value)) > (_INT_MAX if as_integer else sys.float_info.max):
        kind = "an integer (32-bit)" if as_integer else "a finite number"
        raise ValueError(f"option {key!r}: expected {kind}, got {_option_value_text(value)}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"option {key!r}: expected a finite number, got {number}")
    return number


def _option_value_text(value: Any) -> str:
    """repr of an option value, a huge integer by its size (its repr could run to thousands of
    digits, or fail past Python's 4300-digit limit)."""
    if isinstance(value, (int, np.integer)) and abs(int(value)) >= 10**20:
        bits = int(value).bit_length()
        return f"an integer of {bits} bits (about {'-' if value < 0 else ''}2**{bits - 1})"
    return repr(value)


def _checked_string(key: str, value: str, entry: Mapping[str, Any] | None) -> str:
    if "\0" in value:
        raise ValueError(f"option {key!r}: value contains a NUL character: {value!r}")
    if entry is not None and entry["type"] != "string":
        raise TypeError(f"option {key!r}: expected a number ({entry['type']}), got the string {value!r}")
    allowed = entry.get("values") if entry else None
    if allowed and value.lower() not in allowed:
        raise ValueError(f"option {key!r}: expected one of {', '.join(allowed)}, got {value!r}")
    return value


def _allowed_text(entry: Mapping[str, Any] | None) -> str:
    values = entry.get("values") if entry else None
    return "one of " + ", ".join(values) if values else "any text"


def _check_option_range(key: str, number: float, entry: Mapping[str, Any] | None) -> None:
    if entry is None:
        return
    lo, hi = entry["lower"], entry["upper"]
    below = lo is not None and (number <= lo if entry["strict_lower"] else number < lo)
    above = hi is not None and (number >= hi if entry["strict_upper"] else number > hi)
    if below or above:
        text = " ".join(filter(None, [
            None if lo is None else f"{lo:g} {'<' if entry['strict_lower'] else '<='}", key,
            None if hi is None else f"{'<' if entry['strict_upper'] else '<='} {hi:g}"]))
        raise ValueError(f"option {key!r}: expected {text}, got {number:g}")


MODEL_FILE_OPTIONS: Mapping[str, tuple[str | int, ...] | None] = MappingProxyType({
    # termination: tolerances and the barrier target
    **dict.fromkeys(("tol", "dual_inf_tol", "constr_viol_tol", "compl_inf_tol", "acceptable_tol",
                     "acceptable_iter", "acceptable_dual_inf_tol", "acceptable_constr_viol_tol",
                     "acceptable_compl_inf_tol", "acceptable_obj_change_tol", "diverging_iterates_tol",
                     "mu_target")),
    # iteration and time limits
    **dict.fromkeys(("max_iter", "max_cpu_time", "max_wall_time", "max_resto_iter", "max_soc",
                     "max_soft_resto_iters", "max_filter_resets", "accept_after_max_steps",
                     "watchdog_shortened_iter_trigger", "watchdog_trial_iter_max")),
    # the barrier parameter's update
    **dict.fromkeys(("mu_strategy", "mu_oracle", "fixed_mu_oracle", "mu_init", "mu_max", "mu_max_fact",
                     "mu_min", "mu_linear_decrease_factor", "mu_superlinear_decrease_power",
                     "mu_allow_fast_monotone_decrease", "barrier_tol_factor", "tau_min", "sigma_max",
                     "sigma_min", "mehrotra_algorithm", "adaptive_mu_globalization",
                     "adaptive_mu_kkterror_red_iters", "adaptive_mu_kkterror_red_fact",
                     "adaptive_mu_kkt_norm_type", "adaptive_mu_monotone_init_factor",
                     "adaptive_mu_restore_previous_iterate", "adaptive_mu_safeguard_factor",
                     "filter_margin_fact", "filter_max_margin", "quality_function_norm_type",
                     "quality_function_centrality", "quality_function_balancing_term",
                     "quality_function_max_section_steps", "quality_function_section_sigma_tol",
                     "quality_function_section_qf_tol")),
    # the starting point, cold and warm
    **dict.fromkeys(("bound_push", "bound_frac", "slack_bound_push", "slack_bound_frac",
                     "constr_mult_init_max", "bound_mult_init_val", "bound_mult_init_method",
                     "least_square_init_primal", "least_square_init_duals", "warm_start_init_point",
                     "warm_start_bound_push", "warm_start_bound_frac", "warm_start_slack_bound_push",
                     "warm_start_slack_bound_frac", "warm_start_mult_bound_push", "warm_start_mult_init_max",
                     "warm_start_target_mu")),
    # bounds, line search and restoration phase
    **dict.fromkeys(("bound_relax_factor", "honor_original_bounds", "fixed_variable_treatment",
                     "line_search_method", "alpha_for_y", "alpha_for_y_tol", "alpha_min_frac",
                     "alpha_red_factor", "accept_every_trial_step", "corrector_type",
                     "corrector_compl_avrg_red_fact", "skip_corr_if_neg_curv", "skip_corr_in_monotone_mode",
                     "kappa_soc", "kappa_sigma", "kappa_d", "obj_max_inc", "recalc_y", "recalc_y_feas_tol",
                     "s_max", "slack_move", "theta_max_fact", "theta_min_fact", "eta_phi", "delta", "s_phi",
                     "s_theta", "gamma_phi", "gamma_theta", "nu_init", "nu_inc", "rho", "tiny_step_tol",
                     "tiny_step_y_tol", "filter_reset_trigger", "soc_method", "constraint_violation_norm_type",
                     "bound_mult_reset_threshold", "constr_mult_reset_threshold", "expect_infeasible_problem",
                     "expect_infeasible_problem_ctol", "expect_infeasible_problem_ytol", "start_with_resto",
                     "required_infeasibility_reduction", "soft_resto_pderror_reduction_factor",
                     "resto_penalty_parameter", "resto_proximity_weight", "resto_failure_feasibility_threshold",
                     "evaluate_orig_obj_at_resto_trial")),
    # the Hessian: exact or quasi-Newton, and its regularisation
    **dict.fromkeys(("hessian_approximation", "hessian_approximation_space", "limited_memory_aug_solver",
                     "limited_memory_init_val", "limited_memory_init_val_max", "limited_memory_init_val_min",
                     "limited_memory_initialization", "limited_memory_max_history", "limited_memory_max_skipping",
                     "limited_memory_special_for_resto", "limited_memory_update_type",
                     "max_hessian_perturbation", "min_hessian_perturbation", "first_hessian_perturbation",
                     "perturb_inc_fact_first", "perturb_inc_fact", "perturb_dec_fact", "perturb_always_cd",
                     "jacobian_regularization_value", "jacobian_regularization_exponent",
                     "neg_curv_test_tol", "neg_curv_test_reg")),
    # the linear solver: one of the two compiled into the casadi wheel's Ipopt, and its tuning
    "linear_solver": ("mumps", "spral"),
    "linear_system_scaling": ("none", "slack-based"),  # mc19 is HSL's: it loads libhsl
    "dependency_detector": ("none", "mumps"),
    **dict.fromkeys(("linear_scaling_on_demand", "max_refinement_steps", "min_refinement_steps",
                     "residual_ratio_max", "residual_ratio_singular", "residual_improvement_factor",
                     "fast_step_computation", "dependency_detection_with_rhs", "mumps_pivtol",
                     "mumps_pivtolmax", "mumps_permuting_scaling", "mumps_pivot_order", "mumps_scaling",
                     "mumps_dep_tol", "spral_cpu_block_size", "spral_ignore_numa", "spral_max_load_inbalance",
                     "spral_nemin", "spral_order", "spral_pivot_method", "spral_scaling", "spral_scaling_1",
                     "spral_scaling_2", "spral_scaling_3", "spral_small", "spral_small_subtree_threshold",
                     "spral_switch_1", "spral_switch_2", "spral_switch_3", "spral_u", "spral_umax")),
    # scaling of the NLP (equilibration-based and user-scaling need HSL's MC19 or a callback)
    "nlp_scaling_method": ("none", "gradient-based"),
    **dict.fromkeys(("obj_scaling_factor", "nlp_scaling_max_gradient", "nlp_scaling_obj_target_gradient",
                     "nlp_scaling_constr_target_gradient", "nlp_scaling_min_value")),
    # what the terminal shows (levels above 5 are Ipopt's debugging output)
    "print_level": tuple(range(6)),
    **dict.fromkeys(("print_frequency_iter", "print_frequency_time", "print_info_string", "inf_pr_output",
                     "print_user_options", "print_timing_statistics", "timing_statistics", "sb")),
})
"""The allow-list of Ipopt options a model file's ``task.ipopt`` (and so a solver folder's preset
options, layout.json "ipopt" and the C driver's TASK_OPTIONS) may set: name → None (any value the
linked Ipopt takes) or the only values allowed. A model file is data that people mail each other;
these are the algorithmic options (tolerances, limits, barrier, starting point, line search,
Hessian, MUMPS or SPRAL, scaling, terminal print level), none of which names a file, loads a
library, turns on a debugging mode or changes how the driver and Ipopt talk. Every other option of
the linked Ipopt (``output_file``, ``hsllib``, ``option_file_name``, ``derivative_test``, ...) is
refused there, with the reason ``model_option_refusal`` gives, and stays available to the person
at the keyboard: ``absgen solve --option``, ``Solver.solve(options=...)``, ``NAME_set_option``.
The list was drawn up from Ipopt 3.14's option table (``_ipopt_options``); an option added by a
later Ipopt is refused until it is added here on purpose. MUMPS and SPRAL are the linear solvers
compiled into the casadi wheel's Ipopt; ma27/ma57/ma77/ma86/ma97, pardiso and custom load an
external library (``hsllib``, ``pardisolib`` or a default name on the library path)."""


_REFUSAL_REASONS: tuple[tuple[tuple[str, ...], str], ...] = (
    (("output_file", "file_print_level", "file_append", "option_file_name", "ma77_"),
     "it writes or reads a file"),
    (("hsllib", "pardisolib"), "it loads a shared library, which runs that library's code"),
    (("derivative_test", "print_options_", "print_advanced_options", "check_derivatives_for_naninf",
      "findiff_perturbation", "gradient_approximation", "jacobian_approximation",
      "point_perturbation_radius"),
     "it turns on a debugging mode (checks or finite differences that make a solve far slower)"),
    (("grad_f_constant", "hessian_constant", "jac_c_constant", "jac_d_constant", "nlp_lower_bound_inf",
      "nlp_upper_bound_inf", "num_linear_variables", "skip_finalize_solution_call", "replace_bounds",
      "warm_start_entire_iterate", "warm_start_same_structure"),
     "it changes what the generated driver tells Ipopt about the problem, which absgen decides"),
    (("ma27_", "ma57_", "ma86_", "ma97_", "pardiso_", "wsmp_"),
     "it tunes a linear solver the casadi wheel's Ipopt loads from an external library"),
)
"""Why an option is not on MODEL_FILE_OPTIONS, by name prefix (for the message only: the gate is
the allow-list, and a name matched by none of these is refused all the same)."""


_AT_THE_KEYBOARD = ("set it at solve time instead (absgen solve --option, "
                    "Solver.solve(options=...) or NAME_set_option)")


def model_option_refusal(key: str, value: Any = None) -> str | None:
    """Why a model file (or a solver folder's layout.json) may not set Ipopt option ``key`` to
    ``value`` (already of the option's type; None: only the name is asked about); None if it may.
    One sentence, ending with where the option can be set instead."""
    if key not in MODEL_FILE_OPTIONS:
        reason = next((why for prefixes, why in _REFUSAL_REASONS if key.startswith(prefixes)),
                      "it is not on the list of algorithmic options a model file may set "
                      "(absgen.runtime.options.MODEL_FILE_OPTIONS)")
        return f"a model file may not set this option: {reason}; {_AT_THE_KEYBOARD}"
    allowed = MODEL_FILE_OPTIONS[key]
    if allowed is None or value is None:
        return None
    typed = value.lower() if isinstance(value, str) else value
    if typed in allowed:
        return None
    extra = (" (the linear solvers built into the casadi wheel's Ipopt; the others load an external "
             "library)" if key == "linear_solver" else " (higher levels are Ipopt's debugging output)"
             if key == "print_level" else " (the others need an external library or a callback)")
    return (f"a model file may set it only to {', '.join(map(str, allowed))}{extra}, got {value!r}; "
            f"{_AT_THE_KEYBOARD}")


def checked_model_option(key: Any, value: Any, table: Mapping[str, Mapping[str, Any]] | None
                         ) -> tuple[str, str, Any]:
    """checked_option for an option a model file or a solver folder's presets carry: besides the
    linked Ipopt's own rules, only MODEL_FILE_OPTIONS. A name the linked Ipopt does not know is
    reported as checked_option does (with its suggestion); a known one off the list, or a value
    the list does not allow, is a ValueError ``option 'key': <model_option_refusal>``."""
    if isinstance(key, str) and (table is None or key in table) and (why := model_option_refusal(key)):
        raise ValueError(f"option {key!r}: {why}")
    key, kind, typed = checked_option(key, value, table)
    why = model_option_refusal(key, typed)
    if why:
        raise ValueError(f"option {key!r}: {why}")
    return key, kind, typed
