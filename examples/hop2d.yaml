# yaml-language-server: $schema=../absgen/model/schema.json
#
# One short forward hop of the planar hopper in examples/monoped2d.yaml (same robot, fewer
# nodes): from standing at rest, hop at least 0.5 m forward and land standing at rest again.
# Small enough for quick tests. Optional fields are left at their defaults (contact point at
# the shank's tip, friction 1, ground at z = 0, effort weight 1, penalty weight 1000).
# Reference: docs/model-format.md.

name: hop2d
dimension: 2
formulation: relative
gravity: 9.81

bodies:
  body: {mass: 5.0, length: 0.3, com: [0, 0.15]}   # trunk; its frame origin is the hip
  thigh: {mass: 0.6, length: 0.25}
  shank: {mass: 0.4, length: 0.25}

joints:
  base: {type: floating, parent: world, child: body}   # coordinates base.x, base.z, base.pitch
  hip: {parent: body, child: thigh, parent_point: [0, 0], torque_limit: 20, max_speed: 30,
        range: [-1.6, 1.6]}
  knee: {parent: thigh, child: shank, torque_limit: 20, max_speed: 30, range: [0.0, 2.6]}

contacts:
  foot: {body: shank}        # at the shank's tip [0, -0.25]

# Coordinates: base.x, base.z, base.pitch, hip, knee. Standing: hip -0.4, knee 0.8 puts the foot
# straight under the hip, 0.5 cos(0.4) = 0.4605304970014426 m below it, i.e. on the ground.
task:
  nodes: 30
  time_step: 0.03            # nominal 0.87 s
  time_scaling: [0.8, 1.2]
  distance: 0.5
  initial:
    q: [0, 0.4605304970014426, 0, -0.4, 0.8]          # v defaults to rest
  final:
    q: [free, 0.4605304970014426, 0, -0.4, 0.8]       # standing again, x at least 0.5 m on
    v: rest
