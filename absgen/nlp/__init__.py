"""The NLP: dynamics and task transcribed by direct collocation, node by node.

- ``schemes``: the collocation schemes (implicit Euler, trapezoidal, Hermite–Simpson, Radau IIA-3);
- ``collocation``: one interval's defect rows of a scheme;
- ``problem``: the ``Problem`` and its blocks (node, parameter, constraint, cost);
- ``transcription``: ``transcribe(model)`` — variables, constraint blocks, objective and bounds per node;
- ``kernels``: the per-node CasADi functions (residuals, Jacobians, Hessians) the C driver loops over;
- ``layout``: layout.json, the names, shapes and placement rules of every block;
- ``refine``, ``refine_mesh``: mesh refinement of a solved Result (solve, audit, split, re-solve).
"""
