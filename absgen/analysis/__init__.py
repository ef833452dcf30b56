"""``absgen compare``: measure whether absolute orientation coordinates pay off for one model.

The seed chapter (§3.2) asks: "Will the simplified and more sparse expression of the dynamics
offset this many-fold increase in problem size?" Each module measures one part of the answer:

- ``counts``: operation counts of M, C q̇, G, B, φ (and the per-node kernels) per formulation;
- ``sparsity``: per-link Hessian patterns of (C q̇)_i w.r.t. (q, q̇), structural and numerical;
- ``sizes``: variables, constraints, Jacobian and Hessian non-zeros of the transcribed NLP;
- ``timing``: seeded random-start solves of both compiled solvers, in parallel processes;
- ``motion``: one solve per formulation as trajectories and an animated stick figure;
- ``figures``: the matplotlib figures (Agg, no display);
- ``report``: ``report.md`` and ``summary.json``, ending with the measured answer;
- ``command``: the click command that ties them together.

Only ``figures`` and ``motion`` import matplotlib, and only when the command runs, so the rest of
absgen never needs it.
"""
