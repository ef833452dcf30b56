# Mistake: no task section.
name: leg
dimension: 2
formulation: relative
bodies:
  thigh:
    mass: 1.0
    length: 0.5
  shank:
    mass: 1.0
    length: 0.5
joints:
  hip:
    parent: world
    child: thigh
  knee:
    parent: thigh
    child: shank
