# yaml-language-server: $schema=../absgen/model/schema.json
#
# Spatial quadruped with a tail, cheetah-sized (issue 9), on the seed library's DROP TEST: let go
# at rest 1 m above the ground, level and turned 0.2 rad in yaw, it must land so that at the last
# node its body is still at least 0.2 m up and each leg slightly bent, touching the ground as
# cleanly as it can (objective 1000 x the contact penalty, no effort term).
# Two body segments joined by a spine (a Hooke's joint in pitch, then yaw), a two-segment tail
# (Hooke's joints tail-body and tail-tail), four two-link legs with Hooke's hips (abduction, then
# pitch) and rotary knees. mu = 1.3.
# examples/quadruped3d_sprint.yaml is the same robot on the chapter's 5 m sprint.
# Both formulations solve it from the straight-line guess with the spatial default options
# (adaptive barrier and, for this penalty-only objective, a floor of 1e-4 on Ipopt's Hessian
# regularisation: absolute 69 iterations, relative 100, docs/benchmarks.md, "A floor on the
# Hessian's regularisation, and the final roll in relative coordinates"; at first, adaptive
# alone: 246 and 265, Ipopt's monotone barrier 360 and 1103, docs/results.md section 9). From ten
# seeded random starts each (300 s cap per solve, before issue 19) relative converged from 10
# and absolute from none:
#   python benchmarks/bench_quadruped.py solve FOLDER --seeds 0-9 --max-wall-time 300
# (docs/benchmarks.md, "Spatial quadruped", "Ten seeded starts, capped"). The task does not
# forbid landing on the side: from some random starts the optimum lies on its side with
# base.roll at +-pi/2 (the Euler singularity; the solve prints a singularity warning).
# Reference: docs/model-format.md ("3D models").
#
# Conventions: z up, gravity along -z, +x forward, +y to the left. A body's orientation is the
# ZXY Euler sequence R = Rz(yaw) Rx(roll) Ry(pitch) (singular only at roll = +-pi/2). A positive
# pitch turns +z towards +x, so a hanging leg with positive pitch swings its foot towards -x.
# Masses and lengths are the issue's; every body is a uniform solid cylinder: the body segments
# of radius 0.08 m (the issue's), legs and tail of radius 0.01 m (the monoped's legs' radius:
# the issue gives none for the quadruped).

name: quadruped3d
dimension: 3
formulation: absolute
gravity: 9.81

bodies:
  # The two body segments meet at the spine, which is both segments' frame origin: the floating
  # base's x, y, z are the spine's position and base.yaw/roll/pitch the front segment's angles.
  front: {mass: 13.0, tip: [0.31, 0, 0], radius: 0.08}    # along +x, COM mid-segment
  hind: {mass: 13.0, tip: [-0.31, 0, 0], radius: 0.08}    # along -x
  tail1: {mass: 0.4, tip: [-0.38, 0, 0], radius: 0.01}    # the tail continues backwards
  tail2: {mass: 0.2, tip: [-0.38, 0, 0], radius: 0.01}
  # Legs hang along -z from their hips (tip [0, 0, -length], COM mid-link).
  thigh_fl: {mass: 0.171, length: 0.254, radius: 0.01}
  calf_fl: {mass: 0.068, length: 0.247, radius: 0.01}
  thigh_fr: {mass: 0.171, length: 0.254, radius: 0.01}
  calf_fr: {mass: 0.068, length: 0.247, radius: 0.01}
  thigh_hl: {mass: 0.210, length: 0.281, radius: 0.01}
  calf_hl: {mass: 0.160, length: 0.287, radius: 0.01}
  thigh_hr: {mass: 0.210, length: 0.281, radius: 0.01}
  calf_hr: {mass: 0.160, length: 0.287, radius: 0.01}

# Torque limits: +-2 body weights, the monoped's rule 2 x (total mass 27.818 kg) x 9.81 m/s^2 x
# 1 m = 545.79 N m on every actuated coordinate (task.torque_limit); no-load speed 20 rad/s (the
# monoped's). Every joint but the base is actuated.
joints:
  # 6 coordinates base.x, base.y, base.z (m), base.yaw, base.roll, base.pitch (rad).
  base: {type: floating, parent: world, child: front}
  # Spine at the front segment's origin: spine.pitch (about y), then spine.yaw (about the turned
  # z); each within +-pi/3.
  spine: {type: hooke, parent: front, child: hind, parent_point: [0, 0, 0],
          axes: [[0, 1, 0], [0, 0, 1]], max_speed: 20,
          range: {pitch: [-1.0471975511965976, 1.0471975511965976], yaw: [-1.0471975511965976, 1.0471975511965976]}}
  # Tail-body joint at the hind segment's tip, pitch then yaw, each within +-pi/3.
  tail_base: {type: hooke, parent: hind, child: tail1, axes: [[0, 1, 0], [0, 0, 1]], max_speed: 20,
              range: {pitch: [-1.0471975511965976, 1.0471975511965976], yaw: [-1.0471975511965976, 1.0471975511965976]}}
  # Tail-tail joint, each within +-pi/2.
  tail_mid: {type: hooke, parent: tail1, child: tail2, axes: [[0, 1, 0], [0, 0, 1]], max_speed: 20,
             range: {pitch: [-1.5707963267948966, 1.5707963267948966], yaw: [-1.5707963267948966, 1.5707963267948966]}}
  # Hips at the segments' ends, on their sides (y = +-0.08, the body's radius): hip.roll
  # (abduction, within +-pi/4), then hip.pitch (within +-pi/2).
  # Knees about -y: a positive knee angle turns the foot forward (+x) relative to the thigh,
  # calf world pitch = thigh world pitch - knee. Front knees within [0, pi] (they bend
  # backwards), hind knees within [-pi, 0] (forwards).
  hip_fl: {type: hooke, parent: front, child: thigh_fl, parent_point: [0.31, 0.08, 0], max_speed: 20,
           range: {roll: [-0.7853981633974483, 0.7853981633974483], pitch: [-1.5707963267948966, 1.5707963267948966]}}
  knee_fl: {parent: thigh_fl, child: calf_fl, axis: [0, -1, 0], max_speed: 20, range: [0.0, 3.141592653589793]}
  hip_fr: {type: hooke, parent: front, child: thigh_fr, parent_point: [0.31, -0.08, 0], max_speed: 20,
           range: {roll: [-0.7853981633974483, 0.7853981633974483], pitch: [-1.5707963267948966, 1.5707963267948966]}}
  knee_fr: {parent: thigh_fr, child: calf_fr, axis: [0, -1, 0], max_speed: 20, range: [0.0, 3.141592653589793]}
  hip_hl: {type: hooke, parent: hind, child: thigh_hl, parent_point: [-0.31, 0.08, 0], max_speed: 20,
           range: {roll: [-0.7853981633974483, 0.7853981633974483], pitch: [-1.5707963267948966, 1.5707963267948966]}}
  knee_hl: {parent: thigh_hl, child: calf_hl, axis: [0, -1, 0], max_speed: 20, range: [-3.141592653589793, 0.0]}
  hip_hr: {type: hooke, parent: hind, child: thigh_hr, parent_point: [-0.31, -0.08, 0], max_speed: 20,
           range: {roll: [-0.7853981633974483, 0.7853981633974483], pitch: [-1.5707963267948966, 1.5707963267948966]}}
  knee_hr: {parent: thigh_hr, child: calf_hr, axis: [0, -1, 0], max_speed: 20, range: [-3.141592653589793, 0.0]}

contacts:   # a foot at each calf's tip, mu = 1.3
  foot_fl: {body: calf_fl, friction: 1.3}
  foot_fr: {body: calf_fr, friction: 1.3}
  foot_hl: {body: calf_hl, friction: 1.3}
  foot_hr: {body: calf_hr, friction: 1.3}

# Joint-space coordinates (24), in order: base.x, base.y, base.z, base.yaw, base.roll,
# base.pitch, spine.pitch, spine.yaw, tail_base.pitch, tail_base.yaw, tail_mid.pitch,
# tail_mid.yaw, hip_fl.roll, hip_fl.pitch, knee_fl, hip_fr.roll, hip_fr.pitch, knee_fr,
# hip_hl.roll, hip_hl.pitch, knee_hl, hip_hr.roll, hip_hr.pitch, knee_hr.
task:
  nodes: 20
  time_step: 0.05263157894736842   # 1.0 s over 19 intervals (1 / 19) ...
  time_scaling: [0.8, 1.2]         # ... each step free within 0.8 h to 1.2 h
  torque_limit: 545.78916
  ground_height: 0.0
  initial:
    # At rest, the spine at x = y = 0, 1 m up; every body level (roll = pitch = 0) and turned
    # 0.2 rad in yaw: the base's yaw 0.2, every joint coordinate 0.
    q: [0, 0, 1.0, 0.2, 0, 0,  0, 0, 0, 0, 0, 0,  0, 0, 0, 0, 0, 0,  0, 0, 0, 0, 0, 0]
    v: rest
  final:
    q: free
    v: free
  final_bounds:
    joints: {base.z: [0.2, .inf]}   # the body at least 0.2 m up at the last node
    bodies:                         # legs slightly bent, in world pitch (signs flipped behind)
      thigh_fl: {pitch: [0.01, .inf]}
      calf_fl: {pitch: [-.inf, -0.01]}
      thigh_fr: {pitch: [0.01, .inf]}
      calf_fr: {pitch: [-.inf, -0.01]}
      thigh_hl: {pitch: [-.inf, -0.01]}
      calf_hl: {pitch: [0.01, .inf]}
      thigh_hr: {pitch: [-.inf, -0.01]}
      calf_hr: {pitch: [0.01, .inf]}
  objective: {effort: 0.0, time: 0.0, penalty: 1000.0}   # 1000 x the contact penalty only
