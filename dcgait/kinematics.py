r"""The hexapod's kinematics: the nominal posture and the kinematic features of each leg.

A leg's features (:data:`LEG_FEATURE_NAMES`) come from forward kinematics of the rendered
URDF (:func:`leg_features`, pytorch-kinematics, float64) and in closed form from the link
lengths (:func:`analytic_leg_features`, TorchScript-able, what the model's context features
test). Frames and joint conventions are :mod:`dcgait.robot`'s.
"""

from __future__ import annotations

import contextlib
import functools
import io
import math
import types

import torch

from .robot import JOINT_LIMITS, LINKS, Morphology, render_urdf

__all__ = ["LEG_FEATURE_BASIS", "LEG_FEATURE_NAMES", "analytic_leg_features", "foot_chains",
           "leg_features", "nominal_posture"]

#: Columns of :func:`leg_features` (per leg).
LEG_FEATURE_NAMES: tuple[str, ...] = ("coxa", "femur", "tibia", "reach", "depth", "extent")
_SIN_HALF_COXA_SWEEP = math.sin((JOINT_LIMITS["coxa"][1] - JOINT_LIMITS["coxa"][0]) / 2)
#: Every column of :func:`analytic_leg_features` but ``depth``, linear in the leg's
#: ``(coxa, femur, tibia, sqrt(tibia^2 - shortest tibia^2))``: the last is
#: ``tibia * sin(splay)`` of the nominal posture, so ``extent`` is
#: ``2 sin(half coxa sweep) (coxa + femur + tibia sin(splay))``.
LEG_FEATURE_BASIS: dict[str, tuple[float, float, float, float]] = {
    "coxa": (1.0, 0, 0, 0), "femur": (0, 1.0, 0, 0), "tibia": (0, 0, 1.0, 0),
    "reach": (1.0, 1.0, 1.0, 0),
    "extent": (2.0 * _SIN_HALF_COXA_SWEEP, 2.0 * _SIN_HALF_COXA_SWEEP, 0,
               2.0 * _SIN_HALF_COXA_SWEEP)}


def foot_chains(urdf: str, dtype: torch.dtype = torch.float64) -> list:
    """Six pytorch-kinematics serial chains ``base -> leg{i}_foot`` from a URDF string;
    ``None`` for a leg without a foot (a missing leg)."""
    import pytorch_kinematics as pk
    import pytorch_kinematics.transforms as tf
    import pytorch_kinematics.urdf as pk_urdf

    # pytorch-kinematics 0.10.0 parses every rpy in float32 and builds the Chain in float32,
    # which puts ~1e-8 m errors on the yawed leg mounts; build in the requested dtype instead.
    def convert_transform(origin):
        if origin is None:
            return tf.Transform3d(dtype=dtype)
        rpy = torch.tensor(origin.rpy, dtype=dtype)
        return tf.Transform3d(rot=tf.quaternion_from_euler(rpy, "sxyz"), pos=origin.xyz,
                              dtype=dtype)

    patched = {"_convert_transform": convert_transform,
               "chain": types.SimpleNamespace(Chain=functools.partial(pk.chain.Chain, dtype=dtype))}
    saved = {name: getattr(pk_urdf, name) for name in patched}
    try:
        for name, value in patched.items():
            setattr(pk_urdf, name, value)
        # urdf_parser_py warns on stderr about PyBullet's <contact> tag, which is valid for us.
        with contextlib.redirect_stderr(io.StringIO()):
            chain = pk.build_chain_from_urdf(urdf.encode() if isinstance(urdf, str) else urdf)
    finally:
        for name, value in saved.items():
            setattr(pk_urdf, name, value)
    frames = set(chain.get_frame_names(exclude_fixed=False))
    return [pk.SerialChain(chain, f"leg{i}_foot", "base", dtype=dtype)
            if f"leg{i}_foot" in frames else None for i in range(6)]


def nominal_posture(lengths: torch.Tensor) -> torch.Tensor:
    """Joint angles of the nominal posture, ``... x 6 x 3`` (coxa, femur, tibia) from lengths.

    Coxa and femur are 0. A leg longer than the shortest one splays its tibia outward until
    its foot reaches the same depth, :math:`\\psi_i = \\arccos(\\min_j L_{j3} / L_{i3})`, so
    that every foot touches the ground with the body level (the asymmetric presets would
    otherwise stand on their long legs, rolled by ~40 degrees). Symmetric robots stand at
    the zero configuration. TorchScript-able.
    """
    tibia = lengths[..., 2]
    depth = tibia.min(dim=-1, keepdim=True).values
    splay = torch.acos(torch.clamp(depth / tibia, max=1.0))
    zeros = torch.zeros_like(splay)
    return torch.stack([zeros, zeros, splay], dim=-1)


def leg_features(morphology: Morphology, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    """Kinematic features of each leg, by forward kinematics of the rendered URDF.

    Columns (:data:`LEG_FEATURE_NAMES`), metres:

    - ``coxa, femur, tibia``: distances between consecutive joint origins and the foot tip at
      the zero configuration (the link lengths, recovered from the URDF);
    - ``reach``: coxa joint to foot tip with the tibia swung out in line with the femur
      (femur 0, tibia :math:`\\pi/2`), the leg's maximum reach;
    - ``depth``: height of the coxa joint above the foot tip in the nominal posture
      (:func:`nominal_posture`);
    - ``extent``: horizontal distance between the foot positions at the coxa's lower and upper
      limits in the nominal posture — the longest stride the leg can sweep.

    The URDF is the robot as built, so a shortened link's columns are its shortened length
    (in the intact robot's posture, which the controller keeps), and a missing leg has no
    foot: its row is its coxa stump's length and zeros.

    Returns:
        ``6 x 6`` tensor (legs x features), equal to :func:`analytic_leg_features` of the
        morphology's lengths to ~1e-12 in float64 for an intact robot.
    """
    chains = foot_chains(render_urdf(morphology), dtype=dtype)
    lo, hi = JOINT_LIMITS["coxa"]
    nominal = nominal_posture(morphology.lengths(dtype))
    rows = []
    for i, chain in enumerate(chains):
        if chain is None:
            rows.append(torch.zeros(len(LEG_FEATURE_NAMES), dtype=dtype).index_fill(
                0, torch.tensor([0]), morphology.coxa[i]))
            continue
        splay = float(nominal[i, 2])
        q = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi / 2], [0.0, 0.0, splay],
                          [lo, 0.0, splay], [hi, 0.0, splay]], dtype=dtype)
        frames = chain.forward_kinematics(q, end_only=False)
        origins = [frames[f"leg{i}_{link}_link"].get_matrix()[:, :3, 3] for link in LINKS]
        foot = frames[f"leg{i}_foot"].get_matrix()[:, :3, 3]
        zero = [o[0] for o in origins] + [foot[0]]
        lengths = [torch.linalg.norm(zero[k + 1] - zero[k]) for k in range(3)]
        reach = torch.linalg.norm(foot[1] - origins[0][1])
        depth = origins[0][2, 2] - foot[2, 2]
        extent = torch.linalg.norm((foot[4] - foot[3])[:2])
        rows.append(torch.stack([*lengths, reach, depth, extent]))
    return torch.stack(rows)


def analytic_leg_features(lengths: torch.Tensor,
                          sin_half_sweep: float = _SIN_HALF_COXA_SWEEP) -> torch.Tensor:
    """Closed form of :func:`leg_features` for leg lengths ``... x 6 x 3``; TorchScript-able.

    ``sin_half_sweep`` is :math:`\\sin` of half the coxa's range (an argument only because
    TorchScript cannot read module-level floats).

    Returns:
        ``... x 6 x 6`` (coxa, femur, tibia, reach, depth, extent per leg).
    """
    # The splay of nominal_posture, computed inline and kept ``... x 6 x 1``: one query's
    # encoder is dominated by per-operation dispatch, so fewer, wider operations.
    coxa, femur, tibia = (lengths.narrow(-1, i, 1) for i in range(3))
    splay = torch.acos(torch.clamp(tibia.amin(dim=-2, keepdim=True) / tibia, max=1.0))
    reach = coxa + femur + tibia
    depth = tibia * torch.cos(splay)
    extent = 2.0 * (coxa + femur + tibia * torch.sin(splay)) * sin_half_sweep
    return torch.cat([lengths, reach, depth, extent], dim=-1)
