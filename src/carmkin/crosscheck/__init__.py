"""An independent engine (numpy kinematics, python-fcl collisions) that re-checks the generator."""
