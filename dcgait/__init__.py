"""dcgait: infer CPG gait parameters for legged robots from a distributed-correspondence
factor graph trained on gaits a genetic algorithm found offline in PyBullet.

The public surface, in data-flow order (see docs/design.md):

>>> from dcgait import Morphology, CPG, tripod_params
>>> Morphology.preset("normal").lengths().shape
torch.Size([6, 3])
"""

from __future__ import annotations

from .cpg import CPG, PARAM_RANGES, pack_params, tripod_params, unpack_params, validate_params
from .kinematics import analytic_leg_features, leg_features
from .robot import PRESETS, JointFault, Morphology, render_urdf

__all__ = [
    "CPG", "PARAM_RANGES", "PRESETS", "JointFault", "Morphology", "analytic_leg_features",
    "leg_features",
    "pack_params", "render_urdf", "tripod_params", "unpack_params", "validate_params",
    "Terrain", "rollout", "RolloutResult", "make_evaluator", "SteadyStateGA", "GAConfig",
    "BehaviorLibrary", "Example", "FeatureSpec", "Discretization", "FactorGraph",
    "load_checkpoint", "beam_search", "sample", "Repertoire", "MapElites",
    "RepertoireConfig",
]

_LAZY = {
    "Terrain": "sim", "rollout": "sim", "RolloutResult": "sim",
    "make_evaluator": "evaluators", "SteadyStateGA": "ga", "GAConfig": "ga",
    "BehaviorLibrary": "library", "Example": "library", "FeatureSpec": "features",
    "Discretization": "features", "FactorGraph": "factor_graph",
    "load_checkpoint": "factor_graph", "beam_search": "search", "sample": "search",
    "Repertoire": "repertoire", "MapElites": "repertoire",
    "RepertoireConfig": "repertoire",
}


def __getattr__(name: str):
    # The later stages pull in PyBullet, TensorBoard and friends; import them on first use.
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'dcgait' has no attribute {name!r}")
