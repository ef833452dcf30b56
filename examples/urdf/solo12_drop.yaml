# yaml-language-server: $schema=../../absgen/model/schema.json
#
# Solo-12 (Open Dynamic Robot Initiative) from its URDF in the example-robot-data package
# (pip install example-robot-data; nothing of it is copied here), on the seed library's DROP TEST:
# let go at rest with its feet 0.1 m above the ground, legs straight down, it must land and end
# with its base at least 0.2 m up, touching the ground as cleanly as it can (1000 x the contact
# penalty, a small effort term). docs/urdf.md explains what is read from the URDF.
#
# The URDF's limits are placeholders (effort 1000 N m, velocity 1000 rad/s, range +-10 rad); the
# real robot's motors give about 2.7 N m (ODRI: 0.025 N m/A x 12 A x gear 9), so every joint is
# overridden to that with no speed limit.
#
# From seeded random starts (benchmarks/bench_urdf.py --seeds 10) this task does not yet meet
# issue 20's >= 8 of 10 within 1000 iterations: relative 0 of 10 with Ipopt's defaults, 3 of 10
# with --option min_hessian_perturbation=1e-4 (the floor bolt_drop.yaml sets), 10 of 10 with it
# within 2000 (--option max_iter=2000): the free end lets a seed's motion crawl along a flat
# valley (docs/urdf.md, "Drop tests from ten seeds").

name: solo12_drop
formulation: relative
robot:
  urdf: package://example-robot-data/robots/solo_description/robots/solo12.urdf
  floating_base: true

joints:
  FL_HAA: {torque_limit: 2.7, max_speed: null}
  FL_HFE: {torque_limit: 2.7, max_speed: null}
  FL_KFE: {torque_limit: 2.7, max_speed: null}
  FR_HAA: {torque_limit: 2.7, max_speed: null}
  FR_HFE: {torque_limit: 2.7, max_speed: null}
  FR_KFE: {torque_limit: 2.7, max_speed: null}
  HL_HAA: {torque_limit: 2.7, max_speed: null}
  HL_HFE: {torque_limit: 2.7, max_speed: null}
  HL_KFE: {torque_limit: 2.7, max_speed: null}
  HR_HAA: {torque_limit: 2.7, max_speed: null}
  HR_HFE: {torque_limit: 2.7, max_speed: null}
  HR_KFE: {torque_limit: 2.7, max_speed: null}

contacts:   # the foot frames (fixed links below the lower legs), mu = 1
  fl: {link: FL_FOOT}
  fr: {link: FR_FOOT}
  hl: {link: HL_FOOT}
  hr: {link: HR_FOOT}

# Coordinates (18): base.x, base.y, base.z, base.yaw, base.roll, base.pitch, then FL_HAA, FR_HAA,
# HL_HAA, HR_HAA, FL_HFE, FL_KFE, FR_HFE, FR_KFE, HL_HFE, HL_KFE, HR_HFE, HR_KFE.
task:
  nodes: 20
  time_step: 0.05263157894736842   # 1.0 s over 19 intervals ...
  time_scaling: [0.8, 1.2]         # ... each step free within 0.8 h to 1.2 h
  initial:
    q: [0, 0, 0.42, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0, 0, 0, 0, 0]
    v: rest
  final:
    q: free
    v: free
  final_bounds:
    joints: {base.z: [0.2, .inf]}
  objective: {effort: 0.001, time: 0.0, penalty: 1000.0}
