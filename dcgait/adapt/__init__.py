"""Few-trial adaptation: a prior from offline data, Bayesian optimization on the robot.

An ask/tell loop (:class:`Adaptation`) proposes the next gait to try on one robot and
terrain, is told each trial's reward, and recommends the gait with the highest posterior
mean; a trial may be a PyBullet rollout or a run of a user's own robot. The priors
(:mod:`dcgait.adapt.priors`) say what each candidate is expected to earn before any trial.
"""

from __future__ import annotations

from .damage_data import (
    DamageRollouts,
    choose_gaits,
    load_damage_rollouts,
    measure_damage,
    mirror_condition,
)
from .loop import ACQUISITIONS, Adaptation, Gait, Trial
from .maps import GaitMap, load_map, map_from_gaits, save_map
from .priors import (
    Candidates,
    DamagePrior,
    ITEPrior,
    KernelRewardModel,
    LearnedPrior,
    Prior,
    RetrievalPrior,
    RewardModel,
    StridePrior,
    UnloadedPrior,
    context_vector,
    library_observations,
)

__all__ = ["ACQUISITIONS", "Adaptation", "Candidates", "DamagePrior", "DamageRollouts", "Gait",
           "GaitMap", "ITEPrior", "KernelRewardModel", "LearnedPrior", "Prior",
           "RetrievalPrior", "RewardModel", "StridePrior", "Trial", "UnloadedPrior",
           "choose_gaits", "context_vector", "library_observations", "load_damage_rollouts",
           "load_map", "map_from_gaits", "measure_damage", "mirror_condition", "save_map"]
