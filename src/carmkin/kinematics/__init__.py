"""Kinematics of the C-arm + table: the Pinocchio model, collisions (coal), the redundancy rule, IK."""
