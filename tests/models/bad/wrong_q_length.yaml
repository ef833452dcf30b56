# Mistake: task.initial.q has 3 values for 4 joints.
name: chain
dimension: 2
formulation: absolute
bodies:
  link1: {mass: 1.0, length: 0.5}
  link2: {mass: 1.0, length: 0.5}
  link3: {mass: 1.0, length: 0.5}
  link4: {mass: 1.0, length: 0.5}
joints:
  j1: {parent: world, child: link1}
  j2: {parent: link1, child: link2}
  j3: {parent: link2, child: link3}
  j4: {parent: link3, child: link4}
task:
  nodes: 40
  time_step: 0.05
  initial: {q: [0, 0, 0]}
  final: {q: [3.14159, 0, 0, 0]}
