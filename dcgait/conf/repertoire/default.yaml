# CVT-MAP-Elites over the CPG parameters (dcgait.repertoire.RepertoireConfig). The budget:
# 15,000 rollouts (screens + confirmations) is about an hour on one core at the 4-7
# rollouts/s measured here; at about 1.6 rollouts per proposal it tries ~9,000 gaits,
# ~4.5 per cell of the 2,000.
rollouts: 15000
cells: 2000            # CVT cells of the duty-factor cube [0, 1]^6
samples: 100000        # uniform points whose k-means gives the cells' centroids
batch_size: 32         # proposals per emitter per iteration (two emitters)
sigma: 0.1             # Gaussian emitter: step per parameter, in units of its range
iso_sigma: 0.05        # iso+line emitter: isotropic step ...
line_sigma: 0.2        # ... and step along the line between two elites
confirm_rollouts: 3    # every elite's reward: the median of this many rollouts
seed: 0                # centroids, initial gaits, emitters, rollout seeds 50,000,000 + 10^6 seed + k
qd_score_offset: -1.0  # QD-score: sum over elites of (reward - offset)
checkpoint_every: 5    # iterations between checkpoints (and rewrites of the output file)
