# The paper's "normal" kinematic model (metres; legs LF, LM, LB, RF, RM, RB).
name: normal
coxa: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
femur: [0.0191, 0.0191, 0.0191, 0.0191, 0.0191, 0.0191]
tibia: [0.1206, 0.1206, 0.1206, 0.1206, 0.1206, 0.1206]
