"""The runtime: what a solver folder carries, with numpy and cffi only (docs/architecture.md).

``load(folder)`` gives a :class:`Solver`; ``Solver.solve`` gives a :class:`Result`. A generated
folder holds a copy of this whole package (``_absgen_runtime/``), so it imports without absgen.

- ``solver``: ``Solver`` (one compiled handle: parameters, bounds, options, solve) and ``load``;
- ``compiled``: the handle's compiled functions (f, g, derivatives, kinematics, joint maps, dynamics);
- ``guesses``: straight-line, random and per-block starting points;
- ``result``: ``Result`` and ``Start``, saved and loaded; ``result_file``: a result file read as data;
  ``files``: the one reader of a handed-over file (the model loader uses it too);
- ``carry``: a solution carried over between formulations (``Solver.guess_from``); ``shift``: one
  moved forward in time for receding-horizon use (``Solver.shifted``);
- ``warm``: how a solve starts from a previous solution (the warm-start policy);
- ``violations``: the constraint rows a solution leaves violated (``Result.violated_rows``);
- ``objective``: the objective's terms as a person reads them (``Result.objective_terms``);
- ``options``: Ipopt options, the linked Ipopt's option table and the check every option meets;
- ``folder``: layout.json, build.json's checksums, the library's ELF structure and the compiled sizes,
  checked before loading; ``memory``: a mesh's solve memory, estimated before allocating;
- ``blocks``: where each block lies in x and g; ``values``: checks on every value handed to C;
- ``mesh``: the run-time mesh's placement rules; ``audit``: re-simulation of a result;
- ``progress``: Ipopt's per-iteration callback as ``Iteration`` records;
- ``tuning``: one BLAS thread and glibc malloc keeping freed memory, before the first solve.
"""

from .folder import DamagedFolderError, load_layout, verify_folder
from .memory import MeshTooLargeError
from .options import (
    DEFAULT_OPTIONS,
    MODEL_FILE_OPTIONS,
    SPATIAL_OPTIONS,
    WARM_START_OPTIONS,
    checked_model_option,
    checked_option,
    option_table,
)
from .progress import Iteration
from .result import Result, Start
from .result_file import ResultFileError
from .solver import Solver, load
from .tuning import process_tuning, tune_process

__all__ = ["DEFAULT_OPTIONS", "MODEL_FILE_OPTIONS", "SPATIAL_OPTIONS", "WARM_START_OPTIONS", "DamagedFolderError",
           "Iteration", "MeshTooLargeError", "Result", "ResultFileError", "Solver", "Start", "checked_model_option",
           "checked_option", "load", "load_layout", "option_table", "process_tuning", "tune_process",
           "verify_folder"]
