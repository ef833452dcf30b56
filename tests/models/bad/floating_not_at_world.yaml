# Mistake: a floating joint whose parent is a body, not the world.
name: hopper
dimension: 2
formulation: relative
bodies:
  body: {mass: 5.0, length: 0.3}
  thigh: {mass: 0.6, length: 0.25}
  shank: {mass: 0.4, length: 0.25}
joints:
  hip: {parent: world, child: thigh}
  knee: {parent: thigh, child: shank}
  base: {type: floating, parent: shank, child: body}
contacts:
  foot: {body: shank}
task:
  nodes: 20
  time_step: 0.05
  initial: {q: [0, 0.5, 0, 0, 0]}
  final: {q: [1, 0.5, 0, 0, 0]}
