# The paper's "asymmetric" kinematic model (metres; legs LF, LM, LB, RF, RM, RB).
name: asymmetric
coxa: [0.05, 0.05, 0.05, 0.1, 0.1, 0.1]
femur: [0.0191, 0.0191, 0.0191, 0.03, 0.03, 0.03]
tibia: [0.1206, 0.1206, 0.1206, 0.24, 0.24, 0.24]
