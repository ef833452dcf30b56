"""Physics: a Model's coordinates and equations of motion, symbolic (CasADi SX).

- ``rotations``: rotation matrices, Euler-angle sequences and their rate maps;
- ``joint_kinematics``: each joint type's relative rotation and constraint rows;
- ``coordinates``: generalised coordinates q and every body's world pose as a function of q,
  in the absolute or the relative formulation;
- ``dynamics``: M, C q̇, G, B, contact Jacobians and joint constraints (seed eq. 3.1);
- ``symbolic``: the same equations in sympy, for people and operation counts;
- ``evaluate``: joint coordinates and contact points of many q at once, as numbers (export).
"""
