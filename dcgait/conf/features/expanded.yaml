# The expanded libraries' features: the paper's (conf/features/paper.yaml) with one
# more leg threshold just inside each corner of the sampled ranges, plus damage features on
# every joint, 2 x 180 x 48 x 366 = 6,324,480 weights.
# Value features, per kind (a, b, k) on the parameter's level: 21 + 20 + 19 = 60.
levels: 21
value:
  equal: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
  at_least: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
  near: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
# Model-and-environment features: 1 behavior + 11 heights + 6 legs x 32
# + 18 joints x (4 torque + 5 locked-angle) = 366.
# Leg thresholds: the paper's, between its "normal" (0.05/0.0191/0.1206) and "tall"
# (0.1/0.03/0.24) links, plus one just above the normal robot's value and one just below the
# tall robot's. Without them the normal robot is below every threshold, so its gait is the
# bias weights that all examples share and L2 pulls towards their average; with them, on the
# validation cells of dcgait validate, the intact mean rose from 0.320 to 0.370
# and the damaged cells' mean gain from +0.087 to +0.148 (`docs/results.md`, "Unseen robots and failed joints").
# Reach = coxa + femur + tibia, depth = tibia, extent = 2 (coxa + femur) sin(0.8)
# (dcgait.kinematics.analytic_leg_features), metres.
context:
  behaviors: [walk]
  obstacle_height: [0.005, 0.010, 0.015, 0.020, 0.025, 0.030, 0.035, 0.040, 0.045, 0.050, 0.055]
  leg:
    coxa: [0.051, 0.0625, 0.075, 0.0875, 0.099]
    femur: [0.0195, 0.0218, 0.0245, 0.0273, 0.0296]
    tibia: [0.123, 0.15, 0.18, 0.21, 0.237]
    reach: [0.193, 0.225, 0.26, 0.30, 0.335, 0.366]
    depth: [0.123, 0.15, 0.18, 0.21, 0.237]
    extent: [0.101, 0.12, 0.14, 0.16, 0.18, 0.185]
  # per joint, on dcgait.robot.Morphology.actuation(): an intact joint (torque 1, not locked)
  # has none of these; the expanded library's weak joints keep 0.01-0.06 of the torque and
  # its locked ones sit at -0.6..0.8 rad
  damage:
    torque: [0.0, 0.02, 0.04, 0.06]
    locked_angle: [-0.6, -0.3, 0.0, 0.3, 0.6]
