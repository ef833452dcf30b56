"""What one ``absgen compare`` run measured, and where: the ``Comparison`` and the run information.

``Comparison`` gathers every measurement of a run (``SweepRow`` one member of a sweep);
``machine`` and ``versions`` describe the computer and software that measured it. ``summary``
turns a Comparison into summary.json, ``report`` into report.md; both, and ``audit_report``,
read it from here, so the arrows run one way.
"""

from __future__ import annotations

import os
import platform
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from absgen.analysis.counts import OpCount
from absgen.analysis.motion import Motion
from absgen.analysis.sizes import ProblemSize
from absgen.analysis.sparsity import ContactPattern, HessianPattern
from absgen.analysis.timing import SolveRecord, TimingStats
from absgen.model.types import PAIR, Model

ORDER = PAIR
QUESTION = ("Will the simplified and more sparse expression of the dynamics offset this "
            "many-fold increase in problem size?")
TIE_BAND = 0.10
"""Median solve-time ratios within 1 ± TIE_BAND count as no clear winner."""


@dataclass(frozen=True)
class SweepRow:
    """One member n of a sweep: Cv operations, NLP sizes, Hessian-kernel operations, timing."""

    n: int
    cv_ops: dict[str, int]
    hess_ops: dict[str, int]
    n_x: dict[str, int]
    nnz_hess: dict[str, int]
    coriolis_nnz: dict[str, int]
    stats: dict[str, TimingStats]


@dataclass
class Comparison:
    """Every measurement of one ``absgen compare`` run (formulation → value where it applies)."""

    model: Model
    terms: dict[str, list[OpCount]]
    kernels: dict[str, list[OpCount]]
    hessians: dict[str, list[HessianPattern]]
    contact_patterns: dict[str, list[ContactPattern]]
    variables: dict[str, list[str]]
    """Formulation → the labels of z = (q, q̇) (their sizes differ in 3D)."""
    contact_note: str
    sizes: dict[str, ProblemSize]
    run: dict[str, Any]
    timing: dict[str, TimingStats] | None = None
    records: list[SolveRecord] = field(default_factory=list)
    sweep: list[SweepRow] | None = None
    motions: dict[str, Motion] | None = None
    figures: dict[str, str] = field(default_factory=dict)
    coordinates: dict[str, list[str]] = field(default_factory=dict)
    """Formulation → the names of q (q1 … qn in the figures)."""
    formulations: tuple[str, ...] = ORDER
    """The formulations measured: the chapter's two, or all three (``absgen compare -f all``); the
    chapter's question (the verdict, ratios, spy figures, motions) is always absolute vs relative."""


# ---------------------------------------------------------------------------- run information


def machine() -> dict[str, Any]:
    """Platform, CPU model, CPU counts and load average (other work perturbs timings) now."""
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpus_available": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "load_average_1_5_15min": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


def _cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), else ``platform.processor()``."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def versions(build_folder: Path | None) -> dict[str, str]:
    """Versions of python, casadi, the Ipopt the solvers link, absgen, numpy and matplotlib."""
    import casadi
    import matplotlib
    import numpy

    from absgen._version import __version__

    return {"python": platform.python_version(), "casadi": casadi.__version__,
            "ipopt": ipopt_version(build_folder), "absgen": __version__,
            "numpy": numpy.__version__, "matplotlib": matplotlib.__version__}


def ipopt_version(build_folder: Path | None) -> str:
    """IPOPT_VERSION from the IpoptConfig.h of the Ipopt a built folder links (its own
    ``find_ipopt``), or of the casadi wheel's Ipopt when nothing was built; "unknown" if unread."""
    try:
        include = _ipopt_include(build_folder)
        text = (include / "IpoptConfig.h").read_text()
        match = re.search(r'#define\s+IPOPT_VERSION\s+"([^"]+)"', text)
        return match.group(1) if match else "unknown"
    except Exception:  # a missing or unusual Ipopt install must not fail the report
        return "unknown"


def _ipopt_include(build_folder: Path | None) -> Path:
    """Include folder of the Ipopt used by ``build_folder`` (or casadi's bundled one)."""
    if build_folder is None:
        import casadi

        return Path(casadi.__file__).parent / "include" / "coin-or"
    import importlib.util

    spec = importlib.util.spec_from_file_location("_absgen_find_ipopt", build_folder / "build_cffi.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return Path(script.find_ipopt()[0])
