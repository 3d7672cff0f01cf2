# The paper's "normal_long_middle" kinematic model (metres; legs LF, LM, LB, RF, RM, RB).
name: normal_long_middle
coxa: [0.05, 0.1, 0.05, 0.05, 0.1, 0.05]
femur: [0.0191, 0.03, 0.0191, 0.0191, 0.03, 0.0191]
tibia: [0.1206, 0.24, 0.1206, 0.1206, 0.24, 0.1206]
