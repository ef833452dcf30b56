# yaml-language-server: $schema=../absgen/model/schema.json
#
# A spatial double pendulum with a ball shoulder (issue 19's "new model"), written from
# docs/model-format.md: two uniform links hang from a fixed point, the upper one on an actuated
# ball joint (three ZXY angles in the world frame), the lower one on a revolute elbow. Starting
# hanging straight down at rest, the arm must swing up in 1 s, with the least effort, to stand
# upright at rest, turned a quarter turn about the vertical (shoulder yaw pi/2, pitch pi; the
# elbow's axis then along world -x instead of +y). Reference: docs/model-format.md ("3D models").
#
# Conventions: z up, gravity along -z; each link hangs along its own -z; a ball joint's angles
# are R = Rz(yaw) Rx(roll) Ry(pitch) in its joint frame (here the world's), singular at
# roll = +-pi/2. The absolute formulation bounds every body's world roll to +-1.3 rad, the
# relative one every ball joint's own roll (absgen.model.types.DEFAULT_ROLL_LIMIT): with a ball
# on the world the two are the same bound, so both formulations solve the same problem.
#
# Why max_speed: the effort is the sum of squared inputs, and a ball joint's inputs are the
# generalised forces of its three angles. Without a speed limit the cheapest way to put energy
# into the arm is to whirl it fast about the vertical (a small torque times a large rate), and
# a 2 s swing-up has many such optima: the two formulations then end at different ones
# (objectives 0.02 to 0.2 from the same start). A DC motor's no-load speed of 20 rad/s on both
# joints rules the whirl out, and the 1 s swing-up below has one optimum that both formulations
# reach from the default start, under Ipopt's monotone barrier and absgen's adaptive one alike
# (docs/benchmarks.md, "The ball-joint pendulum").
#
#   absgen solve examples/pendulum_ball3d.yaml --formulation both

name: pendulum_ball3d
dimension: 3
formulation: absolute
gravity: 9.81

bodies:
  upper: {mass: 1.0, length: 0.5, radius: 0.02}   # uniform cylinders along -z
  lower: {mass: 1.0, length: 0.5, radius: 0.02}

joints:
  # shoulder.yaw, shoulder.roll, shoulder.pitch; a ball joint is unactuated unless asked.
  shoulder: {type: ball, parent: world, child: upper, actuated: true, torque_limit: 20, max_speed: 20}
  # About the upper link's +y, at its tip.
  elbow: {parent: upper, child: lower, torque_limit: 10, max_speed: 20}

# Joint-space coordinates, in order: shoulder.yaw, shoulder.roll, shoulder.pitch, elbow.
task:
  nodes: 21                # 20 intervals of 0.05 s: 1 s
  time_step: 0.05
  initial: {q: [0, 0, 0, 0]}          # hanging straight down, at rest
  final: {q: [1.5707963267948966, 0, 3.141592653589793, 0]}   # upright, a quarter turn round, at rest
