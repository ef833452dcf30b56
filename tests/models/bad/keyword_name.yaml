# Mistake: a model name that is a C keyword.
name: double
dimension: 2
formulation: relative
bodies:
  thigh:
    mass: 1.0
    length: 0.5
  shank:
    mass: 1.0
    length: 0.5
joints:
  hip:
    parent: world
    child: thigh
  knee:
    parent: thigh
    child: shank
task:
  nodes: 20
  time_step: 0.05
  initial: {q: [0, 0]}
  final: {q: [3.14159, 0]}
