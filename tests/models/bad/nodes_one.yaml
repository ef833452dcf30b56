# Mistake: a task with a single node.
name: leg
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
  nodes: 1
  time_step: 0.05
  initial: {q: [0, 0]}
  final: {q: [3.14159, 0]}
