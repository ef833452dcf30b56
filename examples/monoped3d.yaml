# yaml-language-server: $schema=../absgen/model/schema.json
#
# Spatial one-legged hopper, the seed library's DROP TEST: a trunk on a two-segment leg is let go
# at rest 1 m above the ground, level and turned 0.2 rad in yaw, and must land so that at the
# last node its trunk is still at least 0.2 m up and its leg slightly bent, touching the ground
# as cleanly as it can (objective 1000 x the contact penalty, no effort term). The robot is the
# chapter's (issue 9): body 5 kg, 0.4 m along +x; thigh 0.6 kg and shank 0.4 kg, 0.25 m each;
# uniform cylinders; Hooke's hip, rotary knee; mu = 1.
# examples/monoped3d_sprint.yaml is the same robot on the chapter's 5 m sprint.
# Reference: docs/model-format.md ("3D models").
# The objective is degenerate: every landing without contact penalty scores 0 (the seed's task,
# kept as it is). absgen solves spatial models from a cold start with Ipopt's adaptive barrier
# (absgen.runtime.options.SPATIAL_OPTIONS) and, for an objective of penalties alone like this one,
# a floor of 1e-4 on Ipopt's Hessian regularisation (PENALTY_ONLY_OPTIONS): 116 iterations in either
# formulation from the default straight-line guess (docs/benchmarks.md, "A floor on the Hessian's
# regularisation, and the final roll in relative coordinates").
#
# Conventions: z up, gravity along -z. A body's orientation is the ZXY Euler sequence
# R = Rz(yaw) Rx(roll) Ry(pitch) (singular only at roll = +-pi/2). A positive pitch turns +z
# towards +x, so a hanging link with positive pitch swings its lower end towards -x.

name: monoped3d
dimension: 3
formulation: absolute
gravity: 9.81

bodies:
  # The trunk: a uniform solid cylinder 0.4 m long along +x, radius 0.05 m (chosen here: the
  # issue gives none; 5 kg in it is a density of 1590 kg/m^3). Its frame origin is its centre
  # of mass, so the floating base's x, y, z are the trunk's COM and base.yaw/roll/pitch its
  # world angles. tip [0.2, 0, 0] is its front end (where plots draw it to); length 0.4 is the
  # cylinder's full length (inertia: m r^2/2 = 0.00625 about x, m (3 r^2 + l^2)/12 = 0.0698
  # about y and z).
  body: {mass: 5.0, length: 0.4, tip: [0.2, 0, 0], com: [0, 0, 0], radius: 0.05}
  # Legs: uniform cylinders of radius 0.01 m hanging along -z from their joint, COM mid-link
  # (the default), tip [0, 0, -0.25] (the default, from length).
  thigh: {mass: 0.6, length: 0.25, radius: 0.01}
  shank: {mass: 0.4, length: 0.25, radius: 0.01}

# Torque limits: +-2 body weights, the rule being 2 x (total mass 6 kg) x 9.81 m/s^2 x 1 m
# = 117.72 N m on every actuated coordinate; no-load speed 20 rad/s.
joints:
  # The floating base: 6 coordinates base.x, base.y, base.z (m), base.yaw, base.roll,
  # base.pitch (rad), always the first six.
  base: {type: floating, parent: world, child: body}
  # Hooke's hip under the trunk's centre: first hip.roll (abduction, about the trunk's x), then
  # hip.pitch (about the turned y); both actuated.
  hip:
    type: hooke
    parent: body
    child: thigh
    parent_point: [0, 0, 0]
    torque_limit: 117.72
    max_speed: 20
    range: {pitch: [-1.5707963267948966, 1.5707963267948966]}   # hip pitch in [-pi/2, pi/2]
  # Rotary knee about -y, so that a positive knee angle (range [0, pi]) turns the shank's foot
  # forward (+x) relative to the thigh: shank world pitch = thigh world pitch - knee. Then the
  # drop test's final leg (thigh pitch >= 0.01, shank pitch <= -0.01) is a knee >= 0.02.
  knee:
    type: revolute
    parent: thigh
    child: shank
    axis: [0, -1, 0]
    torque_limit: 117.72
    max_speed: 20
    range: [0.0, 3.141592653589793]   # knee in [0, pi]

contacts:
  foot: {body: shank, friction: 1.0}   # at the shank's tip [0, 0, -0.25]; mu = 1

# Joint-space coordinates, in order: base.x, base.y, base.z, base.yaw, base.roll, base.pitch,
# hip.roll, hip.pitch, knee.
task:
  nodes: 30
  time_step: 0.02413793103448276   # 0.7 s over 29 intervals (0.7 / 29) ...
  time_scaling: [0.8, 1.2]         # ... each step free within 0.8 h to 1.2 h
  ground_height: 0.0
  initial:
    # At rest, the trunk's COM at x = y = 0, 1 m up; every body level (roll = pitch = 0) and
    # turned 0.2 rad in yaw: the base's yaw 0.2 and every joint coordinate 0 (a joint at zero
    # leaves its child in its parent's orientation).
    q: [0, 0, 1.0, 0.2, 0, 0, 0, 0, 0]
    v: rest
  final:
    q: free
    v: free
  final_bounds:
    joints: {base.z: [0.2, .inf]}            # the trunk at least 0.2 m up at the last node
    bodies:                                  # the leg slightly bent, in world pitch:
      thigh: {pitch: [0.01, .inf]}           #   knee behind the hip
      shank: {pitch: [-.inf, -0.01]}         #   foot in front of the knee
  objective: {effort: 0.0, time: 0.0, penalty: 1000.0}   # 1000 x the contact penalty only
