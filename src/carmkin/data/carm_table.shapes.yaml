# Collision shapes URDF cannot describe. Each entry replaces the geometry of one <collision> element of
# carm_table.urdf, named "<link>/<collision name>", in both collision engines: the URDF-driven model
# (coal, carmkin.kinematics.robot) and the independent python-fcl engine (carmkin.crosscheck.fcl_engine).
# The URDF keeps, at the same origin, the cylinder that bounds the ellipsoid (radius = the x and y
# semi-axes, length = twice the z semi-axis) for tools that read URDF only.
Table_Vertical/column:
  ellipsoid: [0.26, 0.26, 0.30]   # semi-axes along x, y, z in m (docs/robot.md)
