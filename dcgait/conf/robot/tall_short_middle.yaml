# The paper's "tall_short_middle" kinematic model (metres; legs LF, LM, LB, RF, RM, RB).
name: tall_short_middle
coxa: [0.1, 0.05, 0.1, 0.1, 0.05, 0.1]
femur: [0.03, 0.0191, 0.03, 0.03, 0.0191, 0.03]
tibia: [0.24, 0.1206, 0.24, 0.24, 0.1206, 0.24]
