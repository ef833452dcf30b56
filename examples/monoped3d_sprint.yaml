# yaml-language-server: $schema=../absgen/model/schema.json
#
# The chapter's monoped sprint (eq. 3.5) in space: the spatial one-legged hopper of
# examples/monoped3d.yaml (same bodies, joints, limits and contact; see there) starts standing
# at rest with its foot on the ground and must travel at least 5 m in +x with the least effort.
# The task is the 2D chapter task's (examples/monoped2d_chapter.yaml): 50 nodes of 0.04 s, steps
# free within 0.8-1.2 h, effort weight 1, penalty 1000; the final state fixes only the trunk
# level (roll = pitch = 0), as the 2D one fixes its pitch. Reference: docs/model-format.md.
#
# The one change from the chapter's task: running, not crawling, tumbling or wandering off.
# As in examples/monoped2d.yaml, the floating base's range bounds the trunk at every node (see
# joints.base below): its centre (the hip) at least 0.4 m up, its roll and pitch within a lean
# (0.5 and 0.7 rad), its heading within 0.5 rad of +x and its centre within 0.5 m of the start
# line (y). Without them the chapter's task converges to motions that are not runs: the trunk
# drifts metres sideways, turns many radians in yaw, rolls through the ZXY singularity
# (roll = +-pi/2) or ends lying on the ground (docs/benchmarks.md, "The sprint").
#
# It is solved with Ipopt's monotone barrier update (task.ipopt below, which every solve of the
# generated solver, Python or C, starts from), e.g.
#   absgen solve examples/monoped3d_sprint.yaml --formulation both
# (absolute 879 iterations, relative 1091): the spatial default, the adaptive update, converges
# only in the relative formulation (1422 iterations) and not in the absolute one in 3000.
#
# Conventions: z up, gravity along -z. A body's orientation is the ZXY Euler sequence
# R = Rz(yaw) Rx(roll) Ry(pitch) (singular only at roll = +-pi/2). A positive pitch turns +z
# towards +x, so a hanging link with positive pitch swings its lower end towards -x.

name: monoped3d_sprint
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
  # base.pitch (rad), always the first six. Its range (not in the chapter's task, see the top)
  # holds at every node:
  #   z in [0.4, inf): the hip at least 0.4 m (80 % of the 0.5 m leg) above the ground, so the
  #     trunk never lies on it (the 2D sprint's bound); the start, 0.4605 m, is inside;
  #   roll in [-0.5, 0.5], pitch in [-0.7, 0.7]: the trunk leans at most 29 and 40 degrees
  #     (pitch as in 2D), far from the ZXY singularity at roll = +-pi/2, so no tumbling;
  #   yaw in [-0.5, 0.5]: it heads within 29 degrees of +x (turning round is no run forward);
  #   y in [-0.5, 0.5]: it stays within 0.5 m of the line y = 0 (a 1 m wide lane), so the 5 m
  #     are covered along +x, not by a sideways drift.
  base:
    type: floating
    parent: world
    child: body
    range: {y: [-0.5, 0.5], z: [0.4, .inf], yaw: [-0.5, 0.5], roll: [-0.5, 0.5],
            pitch: [-0.7, 0.7]}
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
  ipopt:
    mu_strategy: monotone    # see the top of this file: adaptive fails the absolute sprint
  nodes: 50
  time_step: 0.04            # nominal duration (50 - 1) * 0.04 = 1.96 s ...
  time_scaling: [0.8, 1.2]   # ... which each step may stretch: 1.568 s to 2.352 s in total
  distance: 5.0              # the trunk must end at least 5 m further in +x than it starts
  ground_height: 0.0
  initial:
    # Standing with the knee bent: hip pitch 0.4 (the knee behind the hip), knee 0.8 (shank
    # world pitch 0.4 - 0.8 = -0.4, the foot forward again). The foot is then straight under
    # the hip (the trunk's COM), at z = base.z - 0.25 cos(0.4) - 0.25 cos(0.4), so for the foot
    # to be exactly on the ground (z = 0): base.z = 0.5 cos(0.4) = 0.4605304970014426 m.
    q: [0, 0, 0.4605304970014426, 0, 0, 0, 0, 0.4, 0.8]
    v: rest
  final:
    q: [free, free, free, free, 0, 0, free, free, free]   # anywhere (in the ranges), level
    v: free                                               # still running
  objective: {effort: 1.0, time: 0.0, penalty: 1000.0}
  contact_penalties: {contact: 1.0, friction: 0.1, slip: 0.1}
