"""Build: a model file to a compiled solver folder, never half-written (docs/architecture.md).

- ``pipeline``: ``build(model, ...)`` — derive, generate, compile, stage — and its report and errors;
- ``staging``: the staging folder beside the target, swapped in atomically once compiled;
- ``bundle``: a folder that carries Ipopt's shared libraries, so it runs without the casadi wheel.

``absgen.build(...)`` is this package called as its function (``absgen._callable``).
"""

from absgen._callable import make_callable
from absgen.build.pipeline import BuildError, BuildReport, build

__all__ = ["BuildError", "BuildReport", "build"]

make_callable(__name__, build)
