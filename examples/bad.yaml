# A model file with mistakes, to show what `absgen check` reports:
#   absgen check examples/bad.yaml
# Every problem is listed at once, each with its line, field and what is allowed.
name: pendulum-2           # not a C identifier
dimension: 2
formulation: absolute
bodies:
  link1: {mass: -1.0, length: 0.5}    # mass must be > 0
  link2: {mas: 1.0, length: 0.5}      # typo: mas
joints:
  j1: {parent: world, child: link1}
  j2: {parent: lnk1, child: link2}    # unknown parent
task:
  nodes: 40
  time_step: 0.05
  initial: {q: [0, 0]}
  final: {q: [3.14159, 0, 0]}         # three values for two joints
