# Mistake: an attachment point on a floating joint (the child's origin is the floating frame).
name: hopper
dimension: 2
formulation: relative
bodies:
  body: {mass: 5.0, length: 0.3}
  thigh: {mass: 0.6, length: 0.25}
  shank: {mass: 0.4, length: 0.25}
joints:
  base: {type: floating, parent: world, child: body, parent_point: [0, 1]}
  hip: {parent: body, child: thigh, parent_point: [0, 0]}
  knee: {parent: thigh, child: shank}
contacts:
  foot: {body: shank}
task:
  nodes: 20
  time_step: 0.05
  initial: {q: [0, 0.5, 0, 0, 0]}
  final: {q: [1, 0.5, 0, 0, 0]}
