# yaml-language-server: $schema=../../absgen/model/schema.json
#
# ANYmal C (ANYbotics) from its URDF in the example-robot-data package (pip install
# example-robot-data; nothing of it is copied here): 13 moving links, 65 fixed links merged into
# them (shells, cameras, battery, feet: docs/urdf.md), on the seed library's DROP TEST: let go at
# rest with its feet 0.1 m above the ground, legs straight down, it must land and end with its
# base at least 0.36 m up (half its start), touching the ground as cleanly as it can (1000 x the
# contact penalty, a small effort term). The URDF's limits are used as they are: 80 N m and
# 7.5 rad/s (absgen's motor line u <= 80 (1 - w / 7.5)) on every joint, HAA within [-0.72, 0.49].
#
# From seeded random starts (benchmarks/bench_urdf.py --seeds 10) this task does not meet issue
# 20's >= 8 of 10: relative 0 of 10 with --option min_hessian_perturbation=1e-4 (the floor
# bolt_drop.yaml sets), every seed at the 1000-iteration cap (docs/urdf.md, "Drop tests from ten
# seeds"); the absolute formulation's seeds were not run.

name: anymal_c_drop
formulation: relative
robot:
  urdf: package://example-robot-data/robots/anymal_c_simple_description/urdf/anymal.urdf
  floating_base: true

contacts:   # the foot frames (fixed links below the shanks), mu = 1
  lf: {link: LF_FOOT}
  rf: {link: RF_FOOT}
  lh: {link: LH_FOOT}
  rh: {link: RH_FOOT}

# Coordinates (18): base.x, base.y, base.z, base.yaw, base.roll, base.pitch, then LF_HAA, LF_HFE,
# LF_KFE, RF_HAA, RF_HFE, RF_KFE, LH_HAA, LH_HFE, LH_KFE, RH_HAA, RH_HFE, RH_KFE (leg by leg).
task:
  nodes: 20
  time_step: 0.05263157894736842   # 1.0 s over 19 intervals ...
  time_scaling: [0.8, 1.2]         # ... each step free within 0.8 h to 1.2 h
  initial:
    q: [0, 0, 0.72297, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0, 0, 0, 0, 0]
    v: rest
  final:
    q: free
    v: free
  final_bounds:
    joints: {base.z: [0.361485, .inf]}
  objective: {effort: 0.001, time: 0.0, penalty: 1000.0}
