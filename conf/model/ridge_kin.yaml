# @package model.ridge_kin
# carmkin's kinematics-informed Ridge: polynomial products (degree 3) of the continuous
# features. FK translations and the matrix-encoded rotation targets are exactly polynomial
# of degree 3 in the prismatic joints and the sin/cos of the revolute joints.
defaults: [/family/base@_here_, _self_]
label: "kinematics-informed Ridge (carmkin: sin/cos features, polynomial degree 3)"
estimator: {_target_: carmkin.learning.families.ridge_kin}
n_trials: 3
fixed: {degree: 3}
sources: {degree: "carmkin: the degree of FK translations and matrix rotations in the prismatic joints and the sin/cos of the revolute ones"}
search:
  alpha: {type: float, low: 1.0e-12, high: 1.0e-3, log: true}
