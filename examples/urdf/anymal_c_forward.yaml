# yaml-language-server: $schema=../../absgen/model/schema.json
#
# ANYmal C from its URDF in the example-robot-data package (see anymal_c_drop.yaml for the
# robot; the URDF's own limits, 80 N m and 7.5 rad/s, are used), on the travel task of
# solo12_forward.yaml: from standing at rest on its four feet it must walk at least 0.5 m in
# +x and stop, standing again at rest (the start's joint angles, the base level), with the
# least effort (plus 1000 x the contact penalty). The gait is free. The floating base's range keeps the motion a walk: the base at least 0.35 m up, roll,
# pitch and yaw within 0.5 rad, y within 0.2 m of the start line. Solved by continuation on
# the distance and the penalty weight (examples/urdf/forward.py; docs/urdf.md has the numbers):
# relative Solve_Succeeded, a trot, 2451 iterations and 80 s of CPU over the 11 stages,
# objective 751.443, the audit failing on this mesh; absolute not finished (2026-12-22).

name: anymal_c_forward
formulation: relative
robot:
  urdf: package://example-robot-data/robots/anymal_c_simple_description/urdf/anymal.urdf
  floating_base: true

joints:
  base: {range: {y: [-0.2, 0.2], z: [0.35, 0.8], yaw: [-0.5, 0.5], roll: [-0.5, 0.5], pitch: [-0.5, 0.5]}}
  # The URDF gives HAA a range ([-0.72, 0.49] and mirrored) but HFE and KFE none: hip flexion
  # within +-1.6 rad, front knees bent backwards [-2.5, 0], hind knees forwards [0, 2.5], so
  # that no knee turns through full circles or folds the wrong way.
  LF_HFE: {range: [-1.6, 1.6]}
  RF_HFE: {range: [-1.6, 1.6]}
  LH_HFE: {range: [-1.6, 1.6]}
  RH_HFE: {range: [-1.6, 1.6]}
  LF_KFE: {range: [-2.5, 0.0]}
  RF_KFE: {range: [-2.5, 0.0]}
  LH_KFE: {range: [0.0, 2.5]}
  RH_KFE: {range: [0.0, 2.5]}

contacts:   # the foot frames (fixed links below the shanks), mu = 1
  lf: {link: LF_FOOT}
  rf: {link: RF_FOOT}
  lh: {link: LH_FOOT}
  rh: {link: RH_FOOT}

# Coordinates (18): base.x, base.y, base.z, base.yaw, base.roll, base.pitch, then LF_HAA, LF_HFE,
# LF_KFE, RF_HAA, RF_HFE, RF_KFE, LH_HAA, LH_HFE, LH_KFE, RH_HAA, RH_HFE, RH_KFE (leg by leg).
task:
  nodes: 30
  time_step: 0.04                  # nominal 1.16 s, each step free within 0.8 h to 1.2 h
  time_scaling: [0.8, 1.2]
  distance: 0.5
  initial:
    # Standing: HFE 0.4, KFE -0.8 in front (hind mirrored), each foot 1.4 cm outside its hip
    # in x, the feet on the ground with the base 0.539544025 m up (Pinocchio's forward kinematics
    # of the same URDF; tests/test_urdf_solve.py checks it).
    q: [0, 0, 0.539544025, 0, 0, 0,  0, 0.4, -0.8,  0, 0.4, -0.8,  0, -0.4, 0.8,  0, -0.4, 0.8]
    v: rest
  final:
    # Standing again, 0.5 m on (distance), at rest: the joints back at the start's angles, the
    # base level at the start's height (so the feet are on the ground), y and yaw free
    # within the range.
    q: [free, free, 0.539544025, free, 0, 0,  0, 0.4, -0.8,  0, 0.4, -0.8,  0, -0.4, 0.8,  0, -0.4, 0.8]
    v: rest
  objective: {effort: 1.0, time: 0.0, penalty: 1000.0}
