# The damage set of field tests of recovery (Cully et al., Nature 2015; Mailer et al., GECCO
# 2021): legs removed, a shortened leg, an unpowered joint, and a locked joint, inflicted on
# each robot below. Load with dcgait.robot.damage_set("field"): one robot per (robot,
# condition), named <robot>_<condition>; its .intact is the pre-damage robot.
# Faults are dcgait.robot.JointFault strings: <leg>:missing, <leg>.<link>:short:<factor>,
# <leg>.<joint>:passive, <leg>.<joint>:locked:<rad>, <leg>.<joint>:torque:<fraction>.
robots: [normal, tall]
conditions:
  # Every leg on its own, not three front/middle/back classes: the robots are mirror
  # symmetric, but a set of gaits is not, so a left leg's loss is a different test of it
  # than the right one's.
  - {name: LF_missing, faults: ["LF:missing"]}
  - {name: LM_missing, faults: ["LM:missing"]}
  - {name: LB_missing, faults: ["LB:missing"]}
  - {name: RF_missing, faults: ["RF:missing"]}
  - {name: RM_missing, faults: ["RM:missing"]}
  - {name: RB_missing, faults: ["RB:missing"]}
  # Two legs: adjacent (neighbours on a side, or the front pair) leave one side or end
  # without support, the hardest case; non-adjacent ones leave a four-legged robot.
  - {name: LF_LM_missing, faults: ["LF:missing", "LM:missing"]}
  - {name: LM_LB_missing, faults: ["LM:missing", "LB:missing"]}
  - {name: LF_RF_missing, faults: ["LF:missing", "RF:missing"]}
  - {name: LF_LB_missing, faults: ["LF:missing", "LB:missing"]}
  - {name: LM_RM_missing, faults: ["LM:missing", "RM:missing"]}
  - {name: LF_RB_missing, faults: ["LF:missing", "RB:missing"]}
  # A leg broken to half its tibia: its foot hangs above the others' in the intact posture.
  - {name: RM_tibia_short, faults: ["RM.tibia:short:0.5"]}
  # A femur with no motor: the leg folds under load and cannot lift.
  - {name: LB_femur_passive, faults: ["LB.femur:passive"]}
  # A femur seized at the stance angle: the leg bears load but cannot lift its foot.
  - {name: RF_femur_locked, faults: ["RF.femur:locked:0.0"]}
