"""``python -m absgen.cli``: the ``absgen`` command, for environments without the console script."""

from absgen.cli.main import main

main()
