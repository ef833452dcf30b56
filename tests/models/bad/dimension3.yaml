# Mistake: a 3D model whose bodies have no inertia (a thin rod is not positive definite in 3D).
name: leg
dimension: 3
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
