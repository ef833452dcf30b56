"""absgen: fast trajectory-optimisation solvers in C from a YAML robot model.

Pipeline (one direction): model → coordinates → dynamics → problem → codegen → build → runtime.
"""

__version__ = "0.1.0"
