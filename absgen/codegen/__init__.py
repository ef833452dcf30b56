"""Code generation: a Problem to the files of a solver folder (CasADi C and jinja2 templates).

- ``generate``: the kernels' C, the rendered templates (``templates/``), layout.json and the
  runtime copy, as a pure function of the Problem (same model, same bytes);
- ``escape``: the one place that turns text into C, Python and Markdown literals.
"""
