"""The ``absgen`` command line: one module per command, all built on ``common``.

- ``main``: the click group and ``check``, ``schema``;
- ``build``, ``solve``, ``refine``, ``plot``, ``sweep``, ``compare``: one command each;
- ``common``: consoles, exit statuses, the user-error exception and shared checks;
- ``progress``: progress display of long work.
"""

from absgen.cli.main import main

__all__ = ["main"]
