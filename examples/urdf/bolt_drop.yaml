# yaml-language-server: $schema=../../absgen/model/schema.json
#
# Bolt (Open Dynamic Robot Initiative), a point-footed biped, from its URDF in the
# example-robot-data package (pip install example-robot-data; nothing of it is copied here):
# DROP TO STANDING: let go at rest with its feet 0.1 m above the ground, legs straight down, it
# must land and end at rest, standing with its base at least 0.3 m up (0.44 m above the feet
# with the legs straight), level (roll and pitch within +-0.1 rad), touching the ground as cleanly as
# it can (1000 x the contact penalty, a small effort term). The URDF's limits are placeholders
# (effort 1000 N m, velocity 1000 rad/s), so every joint is given its actuator's 2.7 N m (the
# ODRI module also used in Solo-12) with no speed limit.
#
# task.ipopt floors Ipopt's Hessian perturbation at 1e-4 (Ipopt's default 1e-20): every landing
# that touches the ground cleanly is (nearly) optimal, so the optimum is degenerate and without
# a floor the inertia correction decays to 1e-20 and the steps along the flat directions blow up.
# From seeds 0-9 (benchmarks/bench_urdf.py --seeds 10) it converged from 10 of 10 in both
# formulations with the floor; without it 0 of 10 (relative) and 0 of 3 (absolute, whose
# default start ran to the cap too); docs/benchmarks.md, "URDF drop tests with a floor on the
# Hessian perturbation".

name: bolt_drop
formulation: relative
robot:
  urdf: package://example-robot-data/robots/bolt_description/robots/bolt.urdf
  floating_base: true

joints:
  FL_HAA: {torque_limit: 2.7, max_speed: null}
  FL_HFE: {torque_limit: 2.7, max_speed: null}
  FL_KFE: {torque_limit: 2.7, max_speed: null}
  FR_HAA: {torque_limit: 2.7, max_speed: null}
  FR_HFE: {torque_limit: 2.7, max_speed: null}
  FR_KFE: {torque_limit: 2.7, max_speed: null}

contacts:   # the foot frames (fixed links below the lower legs), mu = 1
  fl: {link: FL_FOOT}
  fr: {link: FR_FOOT}

# Coordinates (12): base.x, base.y, base.z, base.yaw, base.roll, base.pitch, then FL_HAA, FR_HAA,
# FL_HFE, FL_KFE, FR_HFE, FR_KFE.
task:
  nodes: 20
  time_step: 0.05263157894736842   # 1.0 s over 19 intervals ...
  time_scaling: [0.8, 1.2]         # ... each step free within 0.8 h to 1.2 h
  initial:
    q: [0, 0, 0.5386, 0, 0, 0,  0, 0,  0, 0, 0, 0]
    v: rest
  final:
    q: free
    v: rest
  final_bounds:
    joints: {base.z: [0.3, .inf], base.roll: [-0.1, 0.1], base.pitch: [-0.1, 0.1]}
  objective: {effort: 0.001, time: 0.0, penalty: 1000.0}
  ipopt: {min_hessian_perturbation: 1.0e-4}
