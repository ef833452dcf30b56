# yaml-language-server: $schema=../../absgen/model/schema.json
#
# Solo-12 from its URDF in the example-robot-data package (see solo12_drop.yaml for the robot and
# its motor limits), on the chapter's travel task at a quadruped's scale: from standing at rest
# on its four feet it must walk at least 0.5 m in +x and stop, standing again at rest (the
# start's joint angles, the base level), with the least effort (plus 1000 x the contact
# penalty). The gait is free: the optimiser picks a trot, a bound or a shuffle. As in
# examples/quadruped3d_sprint.yaml the floating base's range keeps the motion a walk: the base
# at least 0.12 m up, roll, pitch and yaw within 0.5 rad, y within 0.2 m of the start line.
#
# Status (2026-12-22, docs/urdf.md "Real robots solved: walking 0.5 m"): NOT solved at the
# penalty weight 1000 below. examples/urdf/forward.py converges through weight 30 (3343
# iterations, 111 s of CPU, objective 0.624454, an odd walk failing the audit), then stops at
# 3000 iterations at 100 and at 300.

name: solo12_forward
formulation: relative
robot:
  urdf: package://example-robot-data/robots/solo_description/robots/solo12.urdf
  floating_base: true

joints:
  base: {range: {y: [-0.2, 0.2], z: [0.12, 0.5], yaw: [-0.5, 0.5], roll: [-0.5, 0.5], pitch: [-0.5, 0.5]}}
  # The URDF's ranges (+-10 rad) are placeholders, dropped as covering [-pi, pi]: without ranges
  # the first solve spun knees through full turns. Abduction within +-0.5, hip flexion within
  # +-1.6, front knees bent backwards [-3, 0], hind knees forwards [0, 3].
  FL_HAA: {torque_limit: 2.7, max_speed: null, range: [-0.5, 0.5]}
  FL_HFE: {torque_limit: 2.7, max_speed: null, range: [-1.6, 1.6]}
  FL_KFE: {torque_limit: 2.7, max_speed: null, range: [-3.0, 0.0]}
  FR_HAA: {torque_limit: 2.7, max_speed: null, range: [-0.5, 0.5]}
  FR_HFE: {torque_limit: 2.7, max_speed: null, range: [-1.6, 1.6]}
  FR_KFE: {torque_limit: 2.7, max_speed: null, range: [-3.0, 0.0]}
  HL_HAA: {torque_limit: 2.7, max_speed: null, range: [-0.5, 0.5]}
  HL_HFE: {torque_limit: 2.7, max_speed: null, range: [-1.6, 1.6]}
  HL_KFE: {torque_limit: 2.7, max_speed: null, range: [0.0, 3.0]}
  HR_HAA: {torque_limit: 2.7, max_speed: null, range: [-0.5, 0.5]}
  HR_HFE: {torque_limit: 2.7, max_speed: null, range: [-1.6, 1.6]}
  HR_KFE: {torque_limit: 2.7, max_speed: null, range: [0.0, 3.0]}

contacts:
  fl: {link: FL_FOOT}
  fr: {link: FR_FOOT}
  hl: {link: HL_FOOT}
  hr: {link: HR_FOOT}

# Coordinates (18): base.x, base.y, base.z, base.yaw, base.roll, base.pitch, then FL_HAA, FR_HAA,
# HL_HAA, HR_HAA, FL_HFE, FL_KFE, FR_HFE, FR_KFE, HL_HFE, HL_KFE, HR_HFE, HR_KFE.
task:
  nodes: 30
  time_step: 0.04                  # nominal 1.16 s, each step free within 0.8 h to 1.2 h
  time_scaling: [0.8, 1.2]
  distance: 0.5
  initial:
    # Standing: HFE 0.8, KFE -1.6 in front (hind mirrored), each foot under its hip, the feet on
    # the ground with the base 0.22294615 m up.
    q: [0, 0, 0.22294615, 0, 0, 0,  0, 0, 0, 0,  0.8, -1.6, 0.8, -1.6, -0.8, 1.6, -0.8, 1.6]
    v: rest
  final:
    # Standing again, 0.5 m on (distance), at rest: the joints back at the start's angles, the
    # base level at the start's height (so the feet are on the ground), y and yaw free
    # within the range.
    q: [free, free, 0.22294615, free, 0, 0,  0, 0, 0, 0,  0.8, -1.6, 0.8, -1.6, -0.8, 1.6, -0.8, 1.6]
    v: rest
  objective: {effort: 1.0, time: 0.0, penalty: 1000.0}
