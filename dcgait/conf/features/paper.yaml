# The paper's features (Sec. IV): 2 x 180 x 48 x 132 = 2,280,960 weights.
# Value features, per kind (a, b, k) on the parameter's level: 21 + 20 + 19 = 60.
levels: 21
value:
  equal: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
  at_least: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
  near: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
# Model-and-environment features: 1 behavior + 11 heights + 6 legs x 20 = 132.
# Leg thresholds sit between the paper's "normal" (0.05/0.0191/0.1206) and "tall"
# (0.1/0.03/0.24) links; reach = coxa + femur + tibia, depth = tibia,
# extent = 2 (coxa + femur) sin(0.8) (dcgait.kinematics.analytic_leg_features), metres.
context:
  behaviors: [walk]
  obstacle_height: [0.005, 0.010, 0.015, 0.020, 0.025, 0.030, 0.035, 0.040, 0.045, 0.050, 0.055]
  leg:
    coxa: [0.0625, 0.075, 0.0875]
    femur: [0.0218, 0.0245, 0.0273]
    tibia: [0.15, 0.18, 0.21]
    reach: [0.225, 0.26, 0.30, 0.335]
    depth: [0.15, 0.18, 0.21]
    extent: [0.12, 0.14, 0.16, 0.18]
