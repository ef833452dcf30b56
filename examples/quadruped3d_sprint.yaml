# yaml-language-server: $schema=../absgen/model/schema.json
#
# The chapter's 5 m sprint (eq. 3.5) for the spatial quadruped with a tail of
# examples/quadruped3d.yaml (same bodies, joints, limits and contacts; see there): it starts
# standing at rest on its four feet and must travel at least 5 m in +x with the least effort.
# The task is the 2D chapter task's (examples/monoped2d_chapter.yaml): 50 nodes of 0.04 s, steps
# free within 0.8-1.2 h, effort weight 1, penalty 1000; the final state fixes only the body
# level (roll = pitch = 0). Reference: docs/model-format.md.
#
# The one change from the chapter's task, as in examples/monoped3d_sprint.yaml: the floating
# base's range bounds the front segment at every node (see joints.base below): the spine at
# least 0.35 m up, roll and pitch within a lean (0.5 and 0.7 rad), heading within 0.5 rad of +x,
# the spine within 0.5 m of the start line (y). The monoped's sprint without them converged to
# motions that are not runs (metres of sideways drift, turns of many radians in yaw, rolls
# through the ZXY singularity, the trunk on the ground: docs/benchmarks.md, "The sprint"); the
# quadruped's unconstrained sprint did not finish in 10 minutes, so its optimum is not known.
# With the range, the last iterates of both capped solves below sit on these bounds: the
# relative one reaches every one of them (y -0.5, z 0.35, yaw -0.5 and +0.5, roll -0.5, pitch
# -0.7), the absolute one all but pitch (y -0.5 and +0.5, z 0.35, yaw -0.5, roll +0.5) — the
# optimiser pushes against each (docs/benchmarks.md, "Spatial quadruped", "Sprint").
#
# Status: solved in both formulations from the default start (the straight line), with the
# monotone barrier of task.ipopt below and Ipopt's iteration cap raised (it needs more than its
# default 3000 in absolute):
#   absgen solve examples/quadruped3d_sprint.yaml --formulation both --option max_iter=20000
# relative: Solve_Succeeded after 3139 iterations, 939 s, objective 55.02; absolute:
# Solved_To_Acceptable_Level after 6455 iterations, 2112 s, objective 11.87 (2026-12-15, the
# two solves side by side on the 2 cores). Both are runs within the ranges below (5 m in 1.88
# and 2.11 s), with the contact model's own relaxation left in them: the relative optimum still
# has 4.45 N on a foot 17 mm up (its penalty weight 1000 is not enough there; raised to 1e5
# from that optimum, --param penalty_weight=100000 --guess, it converges again in 3010 iterations
# to objective 46.88 with none), and the absolute one turns both tail links to world roll
# +pi/2, their Euler singularity, at node 48 (the consistency report warns). Numbers, pictures
# and what they answer: docs/results.md section 9 and docs/benchmarks.md ("Sprint, solved").
#
# On the tree of 2026-12-22 (CPU seconds of the process, bench_sprint.py): relative
# Solve_Succeeded after 3194 iterations, 311 s, objective 55.75; absolute not converged at the
# 600 s cap (3288 iterations). Issue 19's target (120 s in one formulation, both within 600 s)
# is not met. A floor on Ipopt's Hessian regularisation (min_hessian_perturbation, the drop
# tests' fix) is not the lever here: at 1e-4 the relative solve is slower (4840 iterations at a
# 400 s cap, unconverged), at 1e-6 as before; it takes absolute to objective 24.3 at the 600 s
# cap (from 1.4e5; 33.9 with the adaptive barrier) but not to a solution. So task.ipopt below
# keeps only the monotone barrier (docs/benchmarks.md, "Sprint: a floor on the Hessian
# regularisation").

# Conventions: z up, gravity along -z, +x forward, +y to the left. A body's orientation is the
# ZXY Euler sequence R = Rz(yaw) Rx(roll) Ry(pitch) (singular only at roll = +-pi/2). A positive
# pitch turns +z towards +x, so a hanging leg with positive pitch swings its foot towards -x.

name: quadruped3d_sprint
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
  # 6 coordinates base.x, base.y, base.z (m), base.yaw, base.roll, base.pitch (rad). Its range
  # (not in the chapter's task, see the top) holds at every node:
  #   z in [0.35, inf): the spine at least 0.35 m (70 % of the 0.501 m front leg) above the
  #     ground, so the trunk (radius 0.08 m) never lies on it; the start, 0.4615 m, is inside;
  #   roll in [-0.5, 0.5], pitch in [-0.7, 0.7]: the front segment leans at most 29 and 40
  #     degrees, far from the ZXY singularity at roll = +-pi/2, so no tumbling or rolling over;
  #   yaw in [-0.5, 0.5]: it heads within 29 degrees of +x (turning round is no run forward);
  #   y in [-0.5, 0.5]: the spine stays within 0.5 m of the line y = 0 (a 1 m wide lane), so
  #     the 5 m are covered along +x, not by a sideways drift.
  base: {type: floating, parent: world, child: front,
         range: {y: [-0.5, 0.5], z: [0.35, .inf], yaw: [-0.5, 0.5], roll: [-0.5, 0.5],
                 pitch: [-0.7, 0.7]}}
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
  ipopt:
    mu_strategy: monotone    # descends faster than the spatial default here (see the top of this file)
  nodes: 50
  time_step: 0.04            # nominal duration (50 - 1) * 0.04 = 1.96 s ...
  time_scaling: [0.8, 1.2]   # ... which each step may stretch: 1.568 s to 2.352 s in total
  distance: 5.0              # the spine must end at least 5 m further in +x than it starts
  torque_limit: 545.78916
  ground_height: 0.0
  initial:
    # Standing level at rest with every foot on the ground (z = 0), the body at height
    # base.z = h. Front legs: hip pitch 0.4 and knee 0.8 (calf world pitch -0.4), so
    # h = (0.254 + 0.247) cos(0.4) = 0.46145155799544546 m. Hind legs (knees bend the other
    # way): hip pitch -b and knee -2b (calf pitch +b) with (0.281 + 0.287) cos(b) = h:
    # b = acos(h / 0.568) = 0.6225147702078392, 2b = 1.2450295404156784.
    q: [0, 0, 0.46145155799544546, 0, 0, 0,  0, 0, 0, 0, 0, 0,
        0, 0.4, 0.8,  0, 0.4, 0.8,
        0, -0.6225147702078392, -1.2450295404156784,  0, -0.6225147702078392, -1.2450295404156784]
    v: rest
  final:
    q: [free, free, free, free, 0, 0,  free, free, free, free, free, free,
        free, free, free, free, free, free, free, free, free, free, free, free]   # body level
    v: free                                                                       # still running
  objective: {effort: 1.0, time: 0.0, penalty: 1000.0}
  contact_penalties: {contact: 1.0, friction: 0.1, slip: 0.1}
