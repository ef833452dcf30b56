# Mistake: a distance to travel for a model without a floating base.
name: hopper
dimension: 2
formulation: relative
bodies:
  thigh: {mass: 0.6, length: 0.25}
  shank: {mass: 0.4, length: 0.25}
joints:
  hip: {parent: world, child: thigh}
  knee: {parent: thigh, child: shank}
task:
  nodes: 20
  time_step: 0.05
  distance: 1.0
  initial: {q: [0, 0]}
  final: {q: [0, 0]}
