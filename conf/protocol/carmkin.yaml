# @package _global_
# carmkin's own protocol: the settings of conf/config.yaml and conf/model/ as they are (continuous
# encodings: sin/cos of the revolute joints, rotation matrices; histogram gradient boosting and
# TPE searches; the kinematics-informed Ridge). `carmkin params protocol=carmkin`.
