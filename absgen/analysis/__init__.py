"""``absgen compare``: measure whether absolute orientation coordinates pay off for one model.

The seed chapter (§3.2) asks: "Will the simplified and more sparse expression of the dynamics
offset this many-fold increase in problem size?" Each module measures one part of the answer:

- ``counts``: operation counts of M, C q̇, G, B, φ (and the per-node kernels) per formulation;
- ``sparsity``: per-link Hessian patterns of (C q̇)_i w.r.t. (q, q̇), structural and numerical;
- ``sizes``: variables, constraints, Jacobian and Hessian non-zeros of the transcribed NLP;
- ``timing``: seeded random-start solves of both compiled solvers, in parallel processes;
- ``motion``: one solve per formulation as trajectories and an animated stick figure;
- ``canvas``: the Agg canvas and PNG writing that ``figures`` and ``motion`` draw on;
- ``figures``: the matplotlib figures (Agg, no display);
- ``comparison``: the ``Comparison`` that gathers every measurement, and the machine and versions;
- ``markdown``: Markdown tables and the formatting of their cells;
- ``audit_report``: the physics audit's parts of report.md and summary.json;
- ``summary``: ``summary.json`` and the measured answer (the verdict's rule);
- ``report``: ``report.md``, one function per section, ending with the answer in words.

The click command that ties them together is ``absgen.cli.compare``. Only ``canvas``,
``figures`` and ``motion`` import matplotlib, and only when the command runs, so the rest of
absgen never needs it.
"""
