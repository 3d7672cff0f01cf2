# dcgait reproduce stage "beyond" (dcgait.studies.beyond.BeyondConfig).
# Beyond the paper: robots and heights neither library contains, and robots with a
# failed joint. Chosen once, before the expanded model was trained, and fixed: the three
# asymmetric robots are dcgait.robot.sample_morphology draws with seed 2027 (symmetries
# pairs, sides, free; the expanded library draws with seed 9), "medium" sits between the
# paper's normal and tall robots; the heights are odd multiples of 5 mm, which both libraries
# skip (they hold 0, 0.01, ..., 0.05 m).
robots:
  - {name: medium, coxa: [0.075, 0.075, 0.075, 0.075, 0.075, 0.075],
     femur: [0.025, 0.025, 0.025, 0.025, 0.025, 0.025],
     tibia: [0.18, 0.18, 0.18, 0.18, 0.18, 0.18]}
  - {name: unseen_pairs, coxa: [0.0805, 0.0975, 0.0973, 0.0805, 0.0975, 0.0973],
     femur: [0.0223, 0.0224, 0.0282, 0.0223, 0.0224, 0.0282],
     tibia: [0.2167, 0.1454, 0.2067, 0.2167, 0.1454, 0.2067]}
  - {name: unseen_sides, coxa: [0.0602, 0.0602, 0.0602, 0.0623, 0.0623, 0.0623],
     femur: [0.021, 0.021, 0.021, 0.0192, 0.0192, 0.0192],
     tibia: [0.198, 0.198, 0.198, 0.1377, 0.1377, 0.1377]}
  - {name: unseen_free, coxa: [0.0512, 0.0994, 0.0757, 0.0885, 0.0565, 0.0726],
     femur: [0.0206, 0.0209, 0.0202, 0.0276, 0.0257, 0.0294],
     tibia: [0.2301, 0.231, 0.1392, 0.1737, 0.1541, 0.1888]}
heights: [0.005, 0.025, 0.045]
# A preset with one failed joint; the baseline is the intact preset's GA gait (paper library).
damaged:
  - {name: normal_LM_femur_locked, base: normal, faults: ["LM.femur:locked:0.0"]}
  - {name: normal_LF_lifted, base: normal, faults: ["LF.femur:locked:0.7"]}
  - {name: tall_RB_tibia_locked, base: tall, faults: ["RB.tibia:locked:-0.4"]}
  - {name: tall_RM_coxa_weak, base: tall, faults: ["RM.coxa:torque:0.02"]}
damaged_heights: [0.0, 0.03]
rollouts: 8              # per candidate, as in Figs. 5-6
width: 8                 # beams per model; as many gaits from every other method
seed: 2000000            # evaluation seeds (no GA run nor the paper experiments use these)
efficiency_budget: 32    # candidates per method in the sample-efficiency traces
efficiency_rollouts: 2   # rollouts per candidate there
# The reference GA on unseen robots: the expanded library's settings (conf/ga/expanded.yaml).
ga: {population: 20, generations: 6, offspring: 10, tournament: 3, mutation_rate: 0.15,
     mutation_scale: 0.1, include_tripod: true, rollouts: 2, reevaluate: 3,
     reselect: 3, reselect_rollouts: 6}
bootstrap_resamples: 2000
# the kept gait of every method again on fresh seeds (from seed + 200, dcgait.seeds), which
# none chose by; every figure and paired test is on these. 12 pairs: the smallest Wilcoxon p (2 / 2^12)
# clears Holm's first threshold over 12 cells (0.05 / 12), which 8 pairs cannot
fresh_rollouts: 12
# The same budget on screened proposals (dcgait.verify.screen): 16 proposals (the 8 beams,
# then 8 draws from the model's distributions) on 2 rollouts each, the 4 best on the 8
# rollouts above: 16 x 2 + 4 x 8 = 64 rollouts, as 8 gaits x 8 rollouts. Chosen on the
# validation cells of dcgait validate (seed-2028 faults) before any test cell ran.
screen: {proposals: 16, screen_rollouts: 2, keep: 4}
