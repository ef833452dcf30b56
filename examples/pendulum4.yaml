# yaml-language-server: $schema=../absgen/model/schema.json
#
# Quadruple-pendulum swing-up: four equal links hanging from a fixed pivot swing from straight
# down at rest to balanced upright at rest. This is the model the benchmark uses; it is the same
# model as absgen.model.chain_model(4, torque_limit=25). Optional fields are left at their
# defaults here; examples/pendulum2.yaml spells them out. Reference: docs/model-format.md.
#
# Conventions: x-z plane, z up, gravity along -z, angles about +y. With all angles zero the
# chain hangs straight down (each link extends along its own -z axis).

name: pendulum4            # C identifier: C prefix and Python module name
dimension: 2               # planar
formulation: absolute      # `absgen build` default: absolute (link world angles) | relative
gravity: 9.81              # m/s^2, along -z

# Four equal links, 1 kg and 0.5 m each. com defaults to mid-link [0, -0.25] and inertia to
# that of a uniform thin rod, m l^2 / 12.
bodies:
  link1: {mass: 1.0, length: 0.5}
  link2: {mass: 1.0, length: 0.5}
  link3: {mass: 1.0, length: 0.5}
  link4: {mass: 1.0, length: 0.5}

# j1 hangs link1 from the world origin; each later joint hangs its child from the parent's tip
# (the default parent_point). All joints are actuated (the default).
joints:
  j1: {parent: world, child: link1}
  j2: {parent: link1, child: link2}
  j3: {parent: link2, child: link3}
  j4: {parent: link3, child: link4}

task:
  nodes: 40                # collocation nodes
  time_step: 0.05          # s: the swing-up takes (40 - 1) * 0.05 = 1.95 s
  torque_limit: 25         # N m, for every actuated joint that sets no torque_limit of its own
  initial:                 # hanging down at rest; one value per joint: j1, j2, j3, j4
    q: [0, 0, 0, 0]
    v: [0, 0, 0, 0]
  final:                   # upright at rest: j1 turns by pi, the rest stay straight
    q: [3.141592653589793, 0, 0, 0]
    v: [0, 0, 0, 0]
