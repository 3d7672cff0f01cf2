# A small variant for quick experiments: one-hot levels only and a few thresholds,
# 2 x 63 x 48 x 22 = 133,056 weights.
levels: 21
value:
  equal: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
context:
  behaviors: [walk]
  obstacle_height: [0.01, 0.02, 0.03, 0.04, 0.05]
  leg:
    tibia: [0.15, 0.21]
    reach: [0.26]
