# yaml-language-server: $schema=../absgen/model/schema.json
#
# Cart-pole swing-up: a cart slides along a horizontal track, pushed by a motor; a pole hangs
# from it on a free (unactuated) hinge. The pole starts hanging straight down at rest and must
# end balanced upright at rest above the cart, back where the cart started, with the least
# effort. Reference: docs/model-format.md.
#
# Conventions: the model lives in the x-z plane, z up, gravity along -z. Angles turn about +y.
# Each link's frame starts at the joint to its parent and the link extends along its -z axis,
# so with every angle zero the pole hangs straight down. Points are written [x, z] in metres.
#
# The cart's joint is prismatic: one translation (m) along an axis in the x-z plane, +x by
# default; the cart keeps its parent's angle (here the world's: it never tilts). In the
# relative formulation q is (cart position, hinge angle); in the absolute one it is (cart
# position, cart's world angle, pole's world angle), and one constraint row holds the cart's
# angle to the world's (0), with one constraint torque per node.

name: cartpole             # C identifier: prefix of the generated C code and the Python module name
dimension: 2               # planar
formulation: relative      # coordinates `absgen build` uses by default: relative (joint coordinates)
                           # or absolute (each body's world angle, plus the cart's position)
gravity: 9.81              # m/s^2 along -z

bodies:
  cart:
    mass: 1.0              # kg
    length: 0.1            # m: drawn as a short stub below the track
    com: [0, 0]            # the cart's mass sits on the track, at its frame origin
    inertia: 0.001         # kg m^2 about y; the cart never turns, so this only conditions the
                           # absolute formulation's extra coordinate (its world angle)
  pole:
    mass: 0.3              # kg
    length: 0.5            # m; com and inertia left out: a uniform rod, COM at [0, -0.25]

joints:
  rail:
    type: prismatic        # a translation along `axis`, the cart's position on the track
    axis: [1, 0]           # unit [x, z] in the parent's frame; default [1, 0] (along +x)
    parent: world
    child: cart
    parent_point: [0, 0]   # the track passes through the world origin
    actuated: true         # the motor pushes the cart (default true)
    torque_limit: 20       # |u| <= 20 N: for a prismatic joint the "torque" is a force
    range: [-1.0, 1.0]     # m: the cart stays within 1 m of the middle of the track
  hinge:
    type: revolute
    parent: cart
    child: pole
    parent_point: [0, 0]   # the hinge sits at the cart's origin, on the track
    actuated: false        # the pole swings freely: the cart is the only motor

# q and v list one value per joint coordinate in joint order: rail (m, m/s), hinge (rad, rad/s).
task:
  nodes: 50                # collocation nodes N
  time_step: 0.04          # s between nodes: the motion lasts (50 - 1) * 0.04 = 1.96 s
  initial:                 # cart at the middle of the track, pole hanging down, at rest
    q: [0, 0]
    v: [0, 0]
  final:                   # cart back at the middle, pole upright (half a turn), at rest
    q: [0, 3.141592653589793]
    v: [0, 0]
  objective:
    effort: 1.0            # weight of h * sum(u^2): minimum effort
