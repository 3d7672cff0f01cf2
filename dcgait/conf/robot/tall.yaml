# The paper's "tall" kinematic model (metres; legs LF, LM, LB, RF, RM, RB).
name: tall
coxa: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
femur: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
tibia: [0.24, 0.24, 0.24, 0.24, 0.24, 0.24]
