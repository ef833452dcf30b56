"""Problem → the files of ``generated/<name>/``, as a pure function of the problem.

Three kinds of output:

1. C for the per-node kernels of ``absgen.nlp.kernels`` (values, Jacobians, Hessians of every
   block, body kinematics, the joint-space maps), as CasADi's code generator writes it. One copy per block, never
   per node; each large kernel in a translation unit of its own and the kernels a solve evaluates
   at every node apart from the others (``kernel_units``), each file compiled at an optimisation
   level chosen by its size and that evaluation share (``optimisation_flags``); a large hot kernel
   that gcc's full register allocators would take long on is written with CasADi's work vector
   instead of locals (``codegen.gcc_cost``).
2. Files rendered by jinja2 from the top-level ``templates/`` folder, one template per output
   file, all from one JSON-ready context (see ``render_context``).
3. ``layout.json`` (the context's layout part) and a verbatim copy of the runtime package (``absgen/runtime/``) so
   the folder imports with only numpy and cffi installed.

Same problem, same bytes: no timestamps, paths or counters enter any file.
"""

from __future__ import annotations

import functools
import hashlib
import json
import re
from pathlib import Path
from typing import Any

import casadi as ca
import jinja2

from absgen._version import __version__
from absgen.codegen import escape
from absgen.codegen.gcc_cost import kernel_shape, uses_work_vector
from absgen.codegen.template_cache import template_cache
from absgen.model.types import FORMULATIONS
from absgen.nlp.kernels import (
    JOINT_MAP_ROLES,
    dynamics_terms_function,
    joint_map_functions,
    joint_map_name,
    kernel_functions,
    kinematics_function,
)
from absgen.nlp.layout import layout_of
from absgen.nlp.problem import Problem
from absgen.runtime.folder import RUNTIME_COPY

TEMPLATES: dict[str, str] = {
    "NAME.h.jinja": "{name}.h",
    "NAME_solver.c.jinja": "{name}_solver.c",
    "CMakeLists.txt.jinja": "CMakeLists.txt",
    "build_cffi.py.jinja": "build_cffi.py",
    "__init__.py.jinja": "__init__.py",
    "README.md.jinja": "README.md",
    "NAME.pc.in.jinja": "{name}.pc.in",
    "NAMEConfig.cmake.in.jinja": "{name}Config.cmake.in",
}
"""Every rendered file: template name → output name (``{name}`` is the problem's name)."""

_RUNTIME = Path(__file__).parent.parent / "runtime"
"""absgen's runtime package, which a solver folder carries whole as ``RUNTIME_COPY`` (numpy and
cffi only: Solver, Result, the mesh rules, the audit, the process tuning)."""


def templates_dir() -> Path:
    """The templates folder: packaged inside absgen in a wheel, top-level in a source checkout."""
    package = Path(__file__).parent.parent
    packaged = package / "templates"
    return packaged if packaged.is_dir() else package.parent / "templates"


@functools.lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    """The one template environment: strict undefined, the escaping filters of absgen.codegen.escape,
    a ``finalize`` that refuses any string printed without one of them, and the compiled-template
    cache (template_cache)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(templates_dir())),
        bytecode_cache=template_cache(),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
        finalize=escape.finalize,
    )
    env.filters.update(escape.FILTERS)
    return env


SPLIT_BYTES = 50_000
"""A kernel function whose C exceeds this many bytes is its own translation unit
``<name>_kernels_<kernel>.c``; the smaller ones share ``<name>_kernels.c`` (and, when there are
many, ``<name>_kernels_shared_<i>.c``: SHARED_UNIT_BYTES). Units compile in parallel
(build_cffi.py, CMake ``--parallel``), so one huge Hessian no longer serialises the build behind
it; a small model keeps one kernels file (one compiler start). See docs/benchmarks.md, "Compile
time as models grow"."""
SHARED_UNIT_BYTES = 200_000
"""The small kernels are spread over ⌊total / SHARED_UNIT_BYTES⌋ shared units (at least one) of
about equal size, so every shared unit has at least this many bytes: a second shared unit only
appears where each half is still above O2_MAX_BYTES and compiles at -O1 as the single file did.
The spatial monoped's 438 KB of small kernels were one -O1 file, 1.9 s of gcc while the other
core had finished; as two 219 KB units they balance the two cores (docs/benchmarks.md)."""


def kernel_list(problem: Problem, functions: dict[str, dict[str, ca.Function]]) -> list[ca.Function]:
    """Every function compiled to C, in a fixed order: per block value, jac, hess; then the body
    kinematics, the joint-space maps and the dynamics terms of the audit."""
    added = [fs[role] for fs in functions.values() for role in ("value", "jac", "hess")]
    added.append(kinematics_function(problem))
    added += list(joint_map_functions(problem).values())
    added.append(dynamics_terms_function(problem))
    return added


def codegen_options(work_vector: bool = False) -> dict[str, Any]:
    """CasADi's CodeGenerator options of every kernels unit; ``work_vector``: temporaries in the
    caller's work vector ``w`` rather than locals (``avoid_stack``, see codegen.gcc_cost)."""
    return {"with_header": True, "casadi_int": "int", "casadi_real": "double",
            **({"avoid_stack": True} if work_vector else {})}


def _dump(stem: str, fs: list[ca.Function], work_vector: bool = False) -> str:
    """One translation unit's C, as ``CodeGenerator.generate`` would write ``<stem>.c``: CasADi's
    helpers (casadi_sq, sparsity tables, ...) are static or carry the ``<stem>_`` prefix, so
    units link together without clashes."""
    cg = ca.CodeGenerator(f"{stem}.c", codegen_options(work_vector))
    for f in fs:
        cg.add(f)
    return _casadi_prolog() + cg.dump() + _CASADI_EPILOG


def _unit_suffix(prefix: str, name: str) -> str:
    """A kernel's name without the model prefix (``pendulum2_dynamics_hess`` → ``dynamics_hess``)."""
    return name[len(prefix) + 1:] if name.startswith(prefix + "_") else name


def hot_kernels(problem: Problem, functions: dict[str, dict[str, ca.Function]]) -> set[str]:
    """The names of the kernels a solve evaluates at every node or interval in every iteration:
    those of the blocks whose instance count grows with the mesh (``count_m`` > 0). The others
    are cold: single-node blocks (initial, final, ...) run once per iteration, the body
    kinematics, joint-space maps and dynamics terms only for guesses, plots and the audit. A
    pure function of the problem, independent of its node count (like the kernels' C)."""
    blocks = (*problem.constraints, *problem.costs)
    return {functions[b.name][role].name() for b in blocks if b.count_m > 0
            for role in ("value", "jac", "hess")}


def kernel_units(problem: Problem, functions: dict[str, dict[str, ca.Function]]
                 ) -> list[tuple[str, list[ca.Function], str]]:
    """The translation units of the kernels: (stem, functions, C text). The hot kernels
    (hot_kernels) and the cold ones never share a unit, so each unit compiles at the level its
    kernels' evaluation share calls for (compile_units). First the shared units of the small hot
    kernels (``<name>_kernels``, then ``<name>_kernels_shared_<i>``: shared_units), then those of
    the small cold kernels (``<name>_kernels_cold``, ``<name>_kernels_cold_shared_<i>``), then one
    unit per function over SPLIT_BYTES in kernel_list order (its C from _large_kernel_text). Sizes
    are those of the function's C alone, so the split is a pure function of the problem."""
    stem = f"{problem.name}_kernels"
    hot = hot_kernels(problem, functions)
    small: dict[bool, list[tuple[ca.Function, int]]] = {True: [], False: []}
    large: list[tuple[str, list[ca.Function], str]] = []
    for f in kernel_list(problem, functions):
        own_stem = f"{stem}_{_unit_suffix(problem.name, f.name())}"
        text = _dump(own_stem, [f])
        if len(text) > SPLIT_BYTES:
            large.append((own_stem, [f], _large_kernel_text(own_stem, f, text, f.name() in hot)))
        else:
            small[f.name() in hot].append((f, len(text)))
    grouped = shared_units(stem, small[True]) + shared_units(f"{stem}_cold", small[False])
    shared = [(unit_stem, fs, _dump(unit_stem, fs)) for unit_stem, fs in grouped]
    stems = [unit_stem for unit_stem, _, _ in shared + large]
    if len(set(stems)) != len(stems):  # a kernel named like a shared unit: never silently overwrite
        raise RuntimeError(f"two kernels translation units would share a name: {sorted(stems)}")
    return [*shared, *large]


def _large_kernel_text(stem: str, f: ca.Function, text: str, hot: bool) -> str:
    """The C of a kernel in a unit of its own: ``text`` (its C with locals), or its C with the work
    vector where gcc_cost.uses_work_vector says so for a hot kernel that compiles at -O1 either way
    (optimisation_flags of both texts' sizes: the work vector's C is about 18 % larger)."""
    if not (hot and optimisation_flags(len(text)) == ["-O1"] and uses_work_vector(*kernel_shape(text))):
        return text
    work = _dump(stem, [f], work_vector=True)
    return work if optimisation_flags(len(work)) == ["-O1"] else text


def shared_units(stem: str, small: list[tuple[ca.Function, int]]) -> list[tuple[str, list[ca.Function]]]:
    """The small kernels (function, bytes of its C alone) spread over ⌊total / SHARED_UNIT_BYTES⌋
    units (at least one): largest first, each onto the unit with the fewest bytes so far (the
    first such), and kept in kernel_list order inside a unit. Stems ``<stem>``, then
    ``<stem>_shared_<i>`` (i = 2, 3, ...): a model with one shared unit keeps its file name. No
    units for no kernels."""
    if not small:
        return []
    count = max(1, sum(size for _, size in small) // SHARED_UNIT_BYTES)
    load = [0] * count
    members: list[list[int]] = [[] for _ in range(count)]
    for index in sorted(range(len(small)), key=lambda i: (-small[i][1], i)):
        unit = load.index(min(load))
        members[unit].append(index)
        load[unit] += small[index][1]
    names = [stem, *(f"{stem}_shared_{i}" for i in range(2, count + 1))]
    return [(name, [small[i][0] for i in sorted(indices)]) for name, indices in zip(names, members)]


def casadi_sources(problem: Problem, functions: dict[str, dict[str, ca.Function]]) -> dict[str, str]:
    """The kernels' C files (kernel_units: ``<name>_kernels.c`` and one
    ``<name>_kernels_<kernel>.c`` per large kernel) and their one header ``<name>_kernels.h``, as
    CasADi's ``generate()`` writes each unit, made -Wextra clean, built in memory.

    ``CodeGenerator.generate`` writes through files and does not report a failed or short
    write (a full disk gave truncated C that then failed to compile); ``dump()`` returns the
    C body as a string instead. What ``generate`` adds around it, and its header, are
    reproduced here (``_casadi_prolog`` / ``kernels_header``); tests/test_codegen.py checks the
    result byte for byte against ``generate`` itself.
    """
    units = kernel_units(problem, functions)
    sources = {f"{stem}.c": mark_unused_parameters(text) for stem, _, text in units}
    header = kernels_header([(stem, [f.name() for f in fs], text) for stem, fs, text in units])
    return {**sources, f"{problem.name}_kernels.h": header}


_CASADI_EPILOG = '#ifdef __cplusplus\n} /* extern "C" */\n#endif\n'


def _casadi_prolog() -> str:
    """The banner and ``extern "C"`` opening CasADi puts at the top of every file it writes."""
    return (f"/* This file was automatically generated by CasADi {ca.CasadiMeta.version()}.\n"
            " *  It consists of: \n"
            " *   1) content generated by CasADi runtime: not copyrighted\n"
            " *   2) template code copied from CasADi source: permissively licensed (MIT-0)\n"
            " *   3) user code: owned by the user\n"
            " *\n"
            " */\n"
            '#ifdef __cplusplus\nextern "C" {\n#endif\n\n')


_DECLARATIONS = """\
int {f}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int {f}_checkout(void);
void {f}_release(int mem);
void {f}_incref(void);
void {f}_decref(void);
casadi_int {f}_n_in(void);
casadi_int {f}_n_out(void);
casadi_real {f}_default_in(casadi_int i);
const char* {f}_name_in(casadi_int i);
const char* {f}_name_out(casadi_int i);
const casadi_int* {f}_sparsity_in(casadi_int i);
const casadi_int* {f}_sparsity_out(casadi_int i);
int {f}_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w);
int {f}_work_bytes(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w);
#define {f}_SZ_ARG {sz_arg}
#define {f}_SZ_RES {sz_res}
#define {f}_SZ_IW {sz_iw}
#define {f}_SZ_W {sz_w}
"""
"""What CasADi 3.8 declares in its header for each added function (SX, no memory objects)."""


def _work_sizes(c_text: str, name: str) -> dict[str, str]:
    """sz_arg, sz_res, sz_iw, sz_w as the generated ``<name>_work`` function sets them (the
    code generator's own sizes: SX work variables become locals, so sz_w is 0, unless the kernel
    is written with the work vector: then its temporaries' count)."""
    match = re.search(rf"^CASADI_SYMBOL_EXPORT int {name}_work\(.*\{{\n"
                      r"  if \(sz_arg\) \*sz_arg = (\d+);\n  if \(sz_res\) \*sz_res = (\d+);\n"
                      r"  if \(sz_iw\) \*sz_iw = (\d+);\n  if \(sz_w\) \*sz_w = (\d+);\n", c_text, re.MULTILINE)
    if match is None:  # internal: CasADi changed its output format
        raise RuntimeError(f"no {name}_work definition in CasADi's generated C")
    return dict(zip(("sz_arg", "sz_res", "sz_iw", "sz_w"), match.groups()))


def kernels_header(units: list[tuple[str, list[str], str]]) -> str:
    """The header ``CodeGenerator.generate`` writes (``with_header``) for one unit, extended to
    several: for each unit (its stem, the names of its functions in the order they were added,
    its C) the declarations of its functions and of its configuration functions."""
    body = ""
    for unit_stem, names, c_text in units:
        body += "".join(_DECLARATIONS.format(f=name, **_work_sizes(c_text, name)) for name in names)
        body += (f"void {unit_stem}_casadi_version(int* major, int* minor, int* patch);\n"
                 f"int {unit_stem}_casadi_int_size(void);\n"
                 f"int {unit_stem}_casadi_real_size(void);\n")
    return (_casadi_prolog()
            + "#ifndef casadi_real\n#define casadi_real double\n#endif\n\n"
            + "#ifndef casadi_int\n#define casadi_int int\n#endif\n\n"
            + body
            + _CASADI_EPILOG)


_DEFINITION = re.compile(r"^((?:static |CASADI_SYMBOL_EXPORT )?[\w\s\*]+?\b\w+)\(([^;]*?)\) \{$")


def mark_unused_parameters(c_source: str) -> str:
    """Add ``(void)name;`` for every parameter of every function definition.

    CasADi 3.8 leaves ``iw``, ``w`` and ``mem`` unused in most generated functions, which
    ``-Wextra`` reports; casting a used parameter to void is harmless.
    """
    lines = []
    for line in c_source.splitlines():
        lines.append(line)
        match = _DEFINITION.match(line)
        if match and match.group(2).strip() not in ("", "void"):
            names = [part.strip().split()[-1].lstrip("*") for part in match.group(2).split(",")]
            lines.append("  " + " ".join(f"(void){n};" for n in names))
    return "\n".join(lines) + "\n"


def render_context(problem: Problem, functions: dict[str, dict[str, ca.Function]],
                   sources: dict[str, str] | None = None) -> dict[str, Any]:
    """The one JSON-serialisable context every template is rendered from. ``sources``: the
    problem's casadi_sources when already generated (else generated here), for the list of C
    files and the optimisation flags of each."""
    if sources is None:
        sources = casadi_sources(problem, functions)
    layout = layout_of(problem, functions)
    def entry(block: dict[str, Any], kind: str) -> dict[str, Any]:
        names = {role: functions[block["name"]][role].name() for role in ("value", "jac", "hess")}
        return {"offset": 0, "rows": 1, "stride": 1, **block, "kind": kind, **names}

    blocks = [entry(c, "constraint") for c in layout["constraints"]] + \
        [entry(c, "cost") for c in layout["costs"]]
    check_identifiers(problem.name, layout, blocks)
    source = Path(problem.model.source).name if problem.model.source else problem.model.name
    return {
        "name": problem.name,
        "NAME": problem.name.upper(),
        "version": __version__,
        "source": escape.display_text(source),
        "layout": layout,
        "blocks": blocks,
        "param_default": [v for b in layout["params"] for v in b["default"]],
        "max_arity": max(b["arity"] for b in blocks),
        "kinematics": f"{problem.name}_body_points",
        "joint_maps": {role: joint_map_name(problem.name, role) for role in JOINT_MAP_ROLES},
        "n_points": 2 * len(problem.model.bodies),
        "point_dim": layout["dimension"],
        "joint_space_guess": bool(layout.get("guess_in_joint_space", False)),
        "strided": "collocation" in layout,
        "mesh_stride": problem.scheme.stride,
        "build_intervals": problem.intervals,
        "formulations": FORMULATIONS,
        "kernels_header": f"{problem.name}_kernels.h",
        "kernels_source": f"{problem.name}_kernels.c",
        "units": compile_units(problem.name, sources, hot_kernels(problem, functions)),
        "driver_flags": DRIVER_FLAGS,
        "module": f"_{problem.name}_cffi",
    }


DRIVER_FLAGS = ["-O2"]
"""The driver's optimisation: small and hot (it loops over nodes, scattering each kernel's output)."""


def compile_units(name: str, sources: dict[str, str], hot: set[str]) -> list[dict[str, Any]]:
    """Every kernels C file, the longest to compile first (so a parallel build starts the
    longest jobs first and the short ones fill in; expected_compile_cost): its file name, size in
    bytes, optimisation flags (optimisation_flags) and whether it holds any of the ``hot``
    kernels. The driver ``<name>_solver.c`` is not listed: the templates compile it with
    DRIVER_FLAGS, last."""
    sizes = {f: len(t) for f, t in sources.items() if f.endswith(".c")}
    is_hot = {f: not hot.isdisjoint(_exported_kernels(sources[f])) for f in sizes}
    flags = {f: optimisation_flags(sizes[f], hot=is_hot[f]) for f in sizes}
    order = sorted(sizes, key=lambda f: (-expected_compile_cost(sizes[f], flags[f]), f))
    return [{"source": f, "bytes": sizes[f], "flags": flags[f], "hot": is_hot[f]} for f in order]


_EXPORTED_KERNEL = re.compile(r"^CASADI_SYMBOL_EXPORT int (\w+)\(const casadi_real\*\* arg", re.MULTILINE)


def _exported_kernels(c_text: str) -> set[str]:
    """The names of the kernel functions a CasADi C file defines."""
    return set(_EXPORTED_KERNEL.findall(c_text))


COMPILE_COST_PER_BYTE = {"-O2": 2.0, "-O1": 1.0, "-O0": 0.25}
"""Relative gcc time per byte of a kernels file at each level, rounded from the spatial
monoped's files (11, 4–8 and 1.4 s per MB at -O2, -O1, -O0): only the order matters. Ordering by
size alone started its 187 KB -O2 Jacobian (2.1 s) after the 219 KB -O1 units (1 s each)."""


def expected_compile_cost(size: int, flags: list[str]) -> float:
    """A kernels file's gcc time in arbitrary units (COMPILE_COST_PER_BYTE at its level)."""
    return size * COMPILE_COST_PER_BYTE[flags[0]]


O2_MAX_BYTES = 64_000
"""Kernels files up to this size compile at -O2 (where it costs well under half a second); above
it -O1. On an idle machine -O1 kernels evaluate as fast as -O2 ones: the time per evaluation of
hop2d, monoped2d and pendulum4 (both formulations, 169-184 KB files) and the spatial monoped was
0.90-1.07x -O2's, same iterations and optimum (docs/benchmarks.md, "Compile time as models grow"),
while gcc takes 1.3-1.9x longer at -O2 (the spatial monoped's 187 KB Jacobian: 2.07 against
1.11 s). The 2D examples' files (64-184 KB) compiled at -O2 before 2026-12-15."""
O1_MAX_BYTES = 4_000_000
"""Larger ones, up to this size, at -O1; beyond it at -O0."""


def optimisation_flags(size: int, hot: bool = True) -> list[str]:
    """The optimisation flags of a kernels C file of ``size`` bytes; ``hot``: it holds a kernel a
    solve evaluates at every node (hot_kernels).

    The rule, from measurements on the spatial quadruped's kernels (docs/benchmarks.md,
    "Compile time as models grow"): CasADi's kernels are straight-line code, where gcc's time
    above -O0 is mostly register allocation and grows with the function's size, while -O2 buys
    nothing over -O1 at run time (the same evaluation time within noise) for 1.5-2x the compile
    time. So: -O2 up to O2_MAX_BYTES, where it costs at most about 2 s; -O1 up to O1_MAX_BYTES
    (about 4 s of gcc per MB; 5-9x faster to evaluate than -O0); -O0 above (about 1.4 s per MB),
    where -O1 alone would take a minute or more. A cold file compiles at -O0 whatever its size:
    its kernels run at most once per iteration, so their slower evaluation (2.75x -O1's on the
    spatial monoped) does not show in a solve, while -O1 would cost 2-3x the compile time
    (docs/benchmarks.md, "First build and rebuilds"). The byte size does not predict gcc's -O1
    time well (Solo-12's 1.76 MB relative Hessian: 61 s, quadruped3d's 2.53 MB one: 11 s); the
    kernels where it would be long are written with the work vector instead (codegen.gcc_cost,
    kernel_units), which keeps their -O1.
    """
    if not hot:
        return ["-O0"]
    if size <= O2_MAX_BYTES:
        return ["-O2"]
    if size <= O1_MAX_BYTES:
        return ["-O1"]
    return ["-O0"]


def check_identifiers(name: str, layout: dict[str, Any], blocks: list[dict[str, Any]]) -> None:
    """Refuse (ValueError) any name the templates print raw that is not a C identifier: the
    model prefix, every node, parameter and constraint block, and every kernel name."""
    escape.c_ident(name)
    for group in ("node", "params", "constraints", "costs"):
        for entry in layout[group]:
            escape.c_ident(entry["name"])
    for block in blocks:
        for role in ("value", "jac", "hess"):
            escape.c_ident(block[role])


def layout_json(layout: dict[str, Any]) -> str:
    """layout.json's text: ASCII only (``ensure_ascii``), so any name or description survives
    as a JSON escape and reads back equal."""
    return json.dumps(layout, indent=2, ensure_ascii=True) + "\n"


def render_templates(context: dict[str, Any]) -> dict[str, str]:
    """Every template of ``TEMPLATES`` rendered with ``context``: output name → text."""
    env = _environment()
    return {
        out.format(name=context["name"]): env.get_template(template).render(context)
        for template, out in TEMPLATES.items()
    }


def runtime_copy() -> dict[str, str]:
    """The runtime package's modules, as the folder's ``_absgen_runtime/`` files, in name order."""
    return {f"{RUNTIME_COPY}/{path.name}": path.read_text() for path in sorted(_RUNTIME.glob("*.py"))}


def write_files(folder: Path, files: dict[str, bytes]) -> None:
    """Write ``generated_files`` into ``folder`` (which exists), with the runtime copy's subfolder."""
    for name, data in files.items():
        path = folder / name
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(data)


def generated_files(problem: Problem) -> dict[str, bytes]:
    """All files of the generated folder, name → bytes, in a fixed order. Pure."""
    functions = kernel_functions(problem)
    sources = casadi_sources(problem, functions)
    context = render_context(problem, functions, sources)
    texts = {
        **sources,
        **render_templates(context),
        "layout.json": layout_json(context["layout"]),
        **runtime_copy(),
    }
    return {name: texts[name].encode() for name in sorted(texts)}


def content_hash(files: dict[str, bytes]) -> str:
    """SHA-256 over every file's name and bytes: equal hashes mean an equal generated folder."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name] + b"\0")
    return digest.hexdigest()
