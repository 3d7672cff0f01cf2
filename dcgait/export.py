r"""Artifacts for the robot: the whole query as one TorchScript module, and a torch.export program.

The query's modules are :mod:`dcgait.robot_inference` (context in, beams out, in float64).
``robot_inference.pt`` (TorchScript, deprecated since torch 2.9 but the format the robot runs:
:class:`~dcgait.robot_inference.RobotInference` of a factor-graph checkpoint,
:class:`~dcgait.robot_inference.ModesInference` of a gait-modes file) and ``cpg.pt`` (the
scripted :class:`~dcgait.cpg.CPG`, to turn a beam into joint targets) are written by
:func:`export_torchscript`; ``scoring_program.pt2`` (``torch.export``, the forward path, of a
factor graph only) by :func:`export_program`. Each carries its documentation, feature spec,
discretization and provenance as extra files.
"""

from __future__ import annotations

import datetime
import json
import os
import warnings
from collections.abc import Mapping
from pathlib import Path

import torch
from torch import Tensor

from ._checks import is_int
from ._io import atomic_write
from .cpg import CPG
from .factor_graph import CheckpointError, FactorGraph
from .features import FeatureSpec, validate_height
from .gait_modes import GaitModes, is_modes_file
from .provenance import file_sha256
from .registry import load_model
from .robot import (
    JOINT_LIMITS,
    JOINT_VELOCITY,
    LEG_NAMES,
    LINKS,
    MAX_LENGTH,
    MIN_LENGTH,
    Morphology,
    joint_names,
)
from .robot_inference import ContextScorer, ModesInference, RobotInference
from .sim import MAX_OBSTACLE_HEIGHT

__all__ = ["export_program", "export_torchscript", "query_beams"]

ARTIFACT_FORMAT = "dcgait.robot_inference"
ARTIFACT_VERSION = 1
#: Messages of torch >= 2.9's TorchScript deprecation warnings (script, save, load).
_TORCHSCRIPT_DEPRECATED = r"`torch\.jit\.\w+` is deprecated"


def query_beams(model_or_checkpoint: RobotInference | FactorGraph | GaitModes | str | Path,
                morphology: Morphology | Tensor, obstacle_height: float,
                behavior: str = "walk", width: int = 8) -> tuple[Tensor, Tensor]:
    """Validate one context and infer its beams (the Python side of :class:`RobotInference`).

    Args:
        model_or_checkpoint: a :class:`RobotInference` or :class:`ModesInference` (eager,
            scripted or loaded with ``torch.jit.load``; its width must be ``width``), a
            :class:`FactorGraph`, a :class:`~dcgait.gait_modes.GaitModes`, or the path of a
            checkpoint or gait-modes file. The latter three are made a module on every call:
            build one once for many queries.
        morphology: a :class:`~dcgait.robot.Morphology` (with its faults, if damaged) or its
            ``6 x 3`` leg lengths (coxa, femur, tibia per leg; metres; intact).
        obstacle_height: metres, in ``[0, 0.1]``.
        behavior: one of the model's behaviors.
        width: the beam width.

    Returns:
        ``params`` (``width x 48`` float64) and ``log_likelihood`` (``width``), best first.

    Raises:
        ValueError: one line, for lengths of the wrong shape or outside
            ``[0.005, 0.5]`` m, a height outside the domain, an unknown behavior, a bad width
            or checkpoint.
    """
    module = _inference_module(model_or_checkpoint, width)
    lengths = _query_lengths(morphology)
    actuation = (morphology.actuation() if isinstance(morphology, Morphology)
                 else Morphology.from_lengths("query", lengths).actuation())
    height = validate_height(obstacle_height, float(module.max_obstacle_height))
    behaviors = list(module.behaviors)
    if behavior not in behaviors:
        raise ValueError(f"context: behavior={behavior!r} is not one of {behaviors}")
    with torch.no_grad():
        params, log_likelihood = module(lengths.unsqueeze(0),
                                        torch.tensor([height], dtype=torch.float64),
                                        torch.tensor([behaviors.index(behavior)]),
                                        actuation.unsqueeze(0))
    return params[0], log_likelihood[0]


def export_torchscript(checkpoint_path: str | Path, out_path: str | Path,
                       spec: FeatureSpec | None = None, width: int = 8,
                       provenance: Mapping | None = None) -> tuple[Path, Path]:
    """Script the whole query and the CPG, for a robot that has torch but not dcgait.

    Writes ``out_path`` (:class:`RobotInference`, or :class:`ModesInference` of a gait-modes
    file; extra files ``feature_spec.json``, ``discretization.json``, ``provenance.json``,
    ``context.md``) and ``cpg.pt`` beside it
    (the scripted :class:`~dcgait.cpg.CPG` with the constants the library's gaits were learned
    with, from the checkpoint's provenance, else the defaults; extra files ``cpg.json``,
    ``joint_targets.md``). Both are written atomically (temporary file, then rename).

    Args:
        checkpoint_path: a :func:`~dcgait.factor_graph.save_checkpoint` or
            :func:`~dcgait.gait_modes.save_modes` file.
        out_path: where to write the inference module, e.g. ``robot_inference.pt``.
        spec: the features the caller expects; a checkpoint of other features is an error.
        width: the beam width.
        provenance: plain data about this export run (config, code revision), stored in
            ``provenance.json`` under ``export``.

    Returns:
        The paths of the inference module and of ``cpg.pt``.

    Raises:
        CheckpointError: one line, for a missing or foreign checkpoint or other features.
        ValueError: for a bad width or CPG constants.
    """
    model, record = _load(checkpoint_path, spec, provenance)
    module = (ModesInference if isinstance(model, GaitModes) else RobotInference)(model, width)
    record["beam_width"] = width
    cpg, constants, source = _cpg(record["training"])
    out_path = Path(out_path)
    cpg_path = out_path.with_name("cpg.pt")
    extra = _documentation(model, record, out_path.name, width)
    cpg_extra = {
        "cpg.json": json.dumps({"constants": constants, "source": source,
                                **_rates(record["training"]),
                                "joints": joint_names(), "joint_limits": JOINT_LIMITS,
                                "joint_velocity": JOINT_VELOCITY}, indent=2),
        "joint_targets.md": _joint_targets_md(cpg, source),
    }
    with warnings.catch_warnings():
        # TorchScript is deprecated since torch 2.9 and warns on every call, but it is the
        # format the robot runs (docs/design.md); the torch.export program is the forward path.
        warnings.filterwarnings("ignore", _TORCHSCRIPT_DEPRECATED, DeprecationWarning)
        scripted = torch.jit.script(module)
        scripted_cpg = torch.jit.script(cpg)
        atomic_write(out_path, lambda f: torch.jit.save(scripted, f, _extra_files=extra))
        atomic_write(cpg_path, lambda f: torch.jit.save(scripted_cpg, f,
                                                        _extra_files=cpg_extra))
    return out_path, cpg_path


def export_program(checkpoint_path: str | Path, out_path: str | Path,
                   spec: FeatureSpec | None = None,
                   provenance: Mapping | None = None) -> Path:
    """Export the scoring function (:class:`ContextScorer`) as a ``torch.export`` program.

    The program maps ``lengths`` (``B x 6 x 3``), ``obstacle_height`` (``B``), ``behavior``
    (``B`` long) and, when the features have damage tests, ``actuation`` (``B x 6 x 3 x 2``)
    to ``log_p_true`` (``B x 48 x L`` float64) with a dynamic batch size; load it
    with ``torch.export.load(path).module()``. Beam search stays outside: it is
    :class:`~dcgait.search.BeamSearch` (or any exact top-k) on the result. Extra files as
    :func:`export_torchscript`'s inference module; written atomically.

    Args:
        checkpoint_path: a :func:`~dcgait.factor_graph.save_checkpoint` file.
        out_path: e.g. ``scoring_program.pt2``.
        spec: the features the caller expects; a checkpoint of other features is an error.
        provenance: plain data about this export run, stored under ``export``.

    Returns:
        ``out_path``.

    Raises:
        CheckpointError: one line, for a missing or foreign checkpoint or other features, or
            a gait-modes file (it has no such scoring function).
    """
    model, record = _load(checkpoint_path, spec, provenance)
    if isinstance(model, GaitModes):
        raise CheckpointError(f"checkpoint {checkpoint_path}: a gait-modes model has no "
                              f"per-parameter scoring program to export; its query is "
                              f"export_torchscript's robot_inference.pt")
    out_path = Path(out_path)
    actuation = torch.stack([torch.ones(2, 6, 3), torch.zeros(2, 6, 3)], dim=-1)
    example = (torch.full((2, 6, 3), 0.1, dtype=torch.float64),
               torch.zeros(2, dtype=torch.float64), torch.zeros(2, dtype=torch.long),
               actuation.to(torch.float64))
    if not any(model.spec.damage_thresholds.values()):
        example = example[:3]  # features blind to damage: the paper's three inputs
    batch = torch.export.Dim("batch", min=1)
    program = torch.export.export(ContextScorer.from_model(model), example,
                                  dynamic_shapes=({0: batch},) * len(example))
    extra = _documentation(model, record, out_path.name)
    atomic_write(out_path, lambda f: torch.export.save(program, f, extra_files=extra))
    return out_path


def _load(checkpoint_path: str | Path, spec: FeatureSpec | None, provenance: Mapping | None,
          ) -> tuple[FactorGraph | GaitModes, dict]:
    """A checkpoint's or gait-modes file's model, and the provenance record of its artifacts
    (``training``: the file's own provenance)."""
    path = Path(checkpoint_path)
    model, training = load_model(path, spec)
    record = {"format": ARTIFACT_FORMAT, "version": ARTIFACT_VERSION,
              "model": "gait_modes" if isinstance(model, GaitModes) else "factor_graph",
              "checkpoint": str(path.resolve()), "checkpoint_sha256": file_sha256(path),
              "torch": torch.__version__, "dtype": "float64",
              "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "export": dict(provenance or {}), "training": training}
    try:
        json.dumps(record)
    except TypeError as e:
        raise ValueError(f"export provenance must be plain data: {e}") from None
    return model, record


def _inference_module(model_or_checkpoint, width: int) -> torch.nn.Module:
    if not is_int(width) or width < 1:
        raise ValueError(f"width must be a positive int, got {width!r}")
    if isinstance(model_or_checkpoint, (str, os.PathLike)):
        kind = ModesInference if is_modes_file(model_or_checkpoint) else RobotInference
        return kind.from_checkpoint(model_or_checkpoint, width=width)
    if isinstance(model_or_checkpoint, FactorGraph):
        return RobotInference(model_or_checkpoint, width)
    if isinstance(model_or_checkpoint, GaitModes):
        return ModesInference(model_or_checkpoint, width)
    module = model_or_checkpoint
    if not all(hasattr(module, a) for a in ("behaviors", "max_obstacle_height", "beam_width")):
        raise ValueError(f"expected a RobotInference or ModesInference (or its TorchScript), a "
                         f"FactorGraph, a GaitModes or a checkpoint path, got "
                         f"{type(module).__name__}")
    if int(module.beam_width) != width:
        raise ValueError(f"the inference module searches width {module.beam_width}, not "
                         f"{width}; build or export one of width {width}")
    return module


def _query_lengths(morphology: Morphology | Tensor) -> Tensor:
    if isinstance(morphology, Morphology):
        return morphology.lengths()
    try:
        lengths = torch.as_tensor(morphology, dtype=torch.float64)
    except (TypeError, ValueError, RuntimeError):
        raise ValueError(f"context: lengths {morphology!r} are not a 6 x 3 array of "
                         f"numbers (metres)") from None
    if lengths.shape != (6, 3):
        raise ValueError(f"context: lengths have shape {tuple(lengths.shape)}, expected 6 x 3 "
                         f"(legs {', '.join(LEG_NAMES)} x {', '.join(LINKS)})")
    # Morphology names the leg and link of a length outside [MIN_LENGTH, MAX_LENGTH].
    return Morphology.from_lengths("query", lengths).lengths()


def _cpg(training: Mapping) -> tuple[CPG, dict, str]:
    """The CPG of the checkpoint's config, else of its library's, else of the defaults; with
    its constants and where they came from.

    The robot must run the oscillators the GA ran when it found the library's gaits, or the
    inferred parameters mean something else; the library's provenance records them.
    """
    sources = (("checkpoint config", training.get("config")),
               ("library config", (training.get("library_provenance") or {}).get("config")))
    for source, config in sources:
        if isinstance(config, Mapping) and isinstance(config.get("cpg"), Mapping):
            constants = dict(config["cpg"])
            try:
                return CPG(**constants), constants, f"{source} (checkpoint provenance)"
            except TypeError as e:
                raise CheckpointError(f"checkpoint provenance: {source} cpg {constants}: "
                                      f"{e}") from None
    cpg = CPG()
    constants = {name: getattr(cpg, name)
                 for name in ("omega", "gamma", "lam", "saturation", "n", "cx", "cy")}
    return cpg, constants, "dcgait.cpg.CPG defaults (the checkpoint records no cpg config)"


def _rates(training: Mapping) -> dict:
    """The control rate and CPG substeps the library's gaits were simulated at, if recorded."""
    config = (training.get("library_provenance") or {}).get("config") or {}
    sim = config.get("sim") or {}
    return {"control_hz": sim.get("control_hz"), "cpg_substeps": sim.get("cpg_substeps")}


def _documentation(model: FactorGraph | GaitModes, record: dict, artifact: str,
                   width: int | None = None) -> dict[str, str]:
    """The extra files: the model's feature spec and discretization, provenance and
    ``context.md``, of the inference module of beam ``width`` or, with ``width=None``, of the
    scoring program."""
    return {"feature_spec.json": json.dumps(model.spec.to_dict(), indent=2),
            "discretization.json": json.dumps(model.discretization.to_dict(), indent=2),
            "provenance.json": json.dumps(record | {"artifact": artifact}, indent=2),
            "context.md": _context_md(model.spec, artifact, width,
                                      isinstance(model, GaitModes))}


def _usage_and_outputs(spec: FeatureSpec, artifact: str, width: int | None, modes: bool,
                       damaged: bool) -> tuple[str, str]:
    """The README's call example and its outputs' description, for a program (``width`` None),
    a factor graph's beam module or a gait-mode model's."""
    shape = f"B x 48 x {spec.levels}"
    if width is None:
        usage = (f'    program = torch.export.load("{artifact}").module()\n'
                 f"    log_p_true = program(lengths, obstacle_height, behavior"
                 f"{', actuation' if damaged else ''})  # {shape}")
        outputs = (f"- `log_p_true`: {shape} float64, log p(phi = true | parameter p at level "
                   f"l, context) (eq. 8).\n  The beams are the exact top-k joint assignments "
                   f"of these independent factors\n  (robot_inference.pt's beam search); level "
                   f"l of parameter p has value `linspace(lo, hi, levels)[l]`\n  of p's kind "
                   f"(`discretization.json`).")
    else:
        usage = (f'    module = torch.jit.load("{artifact}")\n'
                 f"    torch.set_num_threads(1)  # a query is {'~60' if modes else '~80'} "
                 f"small ops: no pool\n"
                 f"    with torch.inference_mode():  # C++: c10::InferenceMode (no_grad: +20 %)\n"
                 f"        params, log_likelihood = module(lengths, obstacle_height, behavior)\n"
                 f"    # a damaged robot: module(lengths, obstacle_height, behavior, actuation)")
        outputs = (f"- `params`: B x {width} x 48 float64, the {width} most likely parameter "
                   f"sets (exact top-{width}), best first.\n  Per leg i: `a_i, b_i, K[i,0..5]` "
                   f"(`module.param_names`); each value is a level of `discretization.json`.\n"
                   f"  Run them with `cpg.pt` (its `joint_targets.md`).\n"
                   f"- `log_likelihood`: B x {width} float64, sum over p of "
                   f"log p(phi_p = true | p, level, context); descending.")
        if modes:
            outputs = (f"- `params`: B x {width} x 48 float64, the {width} most likely (gait "
                       f"mode, levels) of the gait-mode model\n  (exact top-{width}), best "
                       f"first: each a library gait or a variant of one. Per leg i:\n  `a_i, "
                       f"b_i, K[i,0..5]` (`module.param_names`); a parameter on its gait's "
                       f"level is the gait's\n  exact value, any other a level of "
                       f"`discretization.json`. Run them with `cpg.pt` (its\n  "
                       f"`joint_targets.md`).\n"
                       f"- `log_likelihood`: B x {width} float64, log p(mode, levels | "
                       f"context); descending.")
    return usage, outputs


def _context_md(spec: FeatureSpec, artifact: str, width: int | None,
                modes: bool = False) -> str:
    num_behaviors, num_heights = len(spec.behaviors), len(spec.obstacle_heights)
    per_leg = sum(len(t) for t in spec.leg_thresholds.values())
    legs = "\n".join(f"   - `{column} >= t`, t in {list(thresholds)}"
                      for column, thresholds in spec.leg_thresholds.items())
    per_joint = sum(len(t) for t in spec.damage_thresholds.values())
    damage = "".join(
        [f"\n   - `torque fraction <= t`, t in {list(spec.damage_thresholds['torque'])}"
         if spec.damage_thresholds["torque"] else "",
         f"\n   - `locked at an angle >= t` rad, t in "
         f"{list(spec.damage_thresholds['locked_angle'])}"
         if spec.damage_thresholds["locked_angle"] else ""]) or \
        ": none (these features do not see damage)"
    usage, outputs = _usage_and_outputs(spec, artifact, width, modes, bool(per_joint))
    return f"""# {artifact}: context in, {"beams" if width else "factor scores"} out

Needs torch only, not dcgait:

{usage}

## Inputs (batch B)

{"The module checks every call's inputs against these bounds (its attributes `min_length`, "
 "`max_length`, `max_obstacle_height`, `joint_limits`) and raises one line naming the input "
 "and the bound, e.g. `lengths[0, 4, 2] (RM tibia) = -0.12 is outside [0.005, 0.5] m`." if width
 else "The program does not check its inputs: keep them inside these bounds."}

- `lengths`: B x 6 x 3 float, metres; rows are legs {", ".join(LEG_NAMES)}, columns
  {", ".join(LINKS)} (the paper's L_x1, L_x2, L_x3), each in [{MIN_LENGTH}, {MAX_LENGTH}].
- `obstacle_height`: B float, metres, in [0, {MAX_OBSTACLE_HEIGHT}].
- `behavior`: B int64, index into the behaviors: {", ".join(
        f"{i} = {b}" for i, b in enumerate(spec.behaviors))}.
- `actuation`: B x 6 x 3 x 2 float (optional for the TorchScript module; an input of the
  program only when the features have damage tests): per joint (legs as above, joints
  {", ".join(LINKS)}) the torque fraction its motor still gives (1 intact, 0 locked)
  and, for a locked joint, its angle in radians (0 otherwise).

## Context features (C = {spec.counts[3]} booleans, computed inside, in this order)

1. behavior one-hot ({num_behaviors})
2. `obstacle_height >= t` ({num_heights}), t in {list(spec.obstacle_heights)} m
3. per leg, legs {", ".join(LEG_NAMES)} in turn ({per_leg} each), on the leg's analytic
   features (dcgait.kinematics.analytic_leg_features), metres:
{legs or "   - none"}
4. per joint, LF coxa, LF femur, ..., RB tibia in turn ({per_joint} each){damage}

Thresholds hold within 1e-6. `feature_spec.json` is the full spec
(`dcgait.features.FeatureSpec.from_dict`).

## Outputs

{outputs}
"""


def _joint_targets_md(cpg: CPG, source: str) -> str:
    return f"""# cpg.pt: CPG parameters to joint targets (eqs. 1-3)

    cpg = torch.jit.load("cpg.pt")
    x, y = cpg.integrate(params, steps, dt)   # params B x 48 (one beam each); B x (steps+1) x 6
    q = cpg.joint_targets(x, y)               # B x (steps+1) x 18 radians

Constants ({source}):
{cpg.extra_repr()}. `cpg.json` lists them, the control rate and the CPG substeps the gaits
were learned at: integrate `steps * cpg_substeps` fixed RK4 steps of
dt = 1 / (control_hz * cpg_substeps) and send every `cpg_substeps`-th state as the targets
of one control period (the fastest cycles need the finer step; see dcgait/cpg.py). Without
`x0, y0` every leg i starts on its limit cycle at phase 2 pi i / 6.

`joint_targets` maps each leg i's oscillator to its three joints, in URDF order
leg0_coxa, leg0_femur, leg0_tibia, leg1_coxa, ... (legs {', '.join(LEG_NAMES)}):

- coxa  = -side_i * {cpg.stride_scale} * (x_i - cx), side = {cpg.side_sign} (left -1, right +1)
- femur = {cpg.lift_scale} * (max(y_i, cy) - cy): only the upper half-cycle lifts the foot
- tibia = femur

each clipped to its joint limits (coxa {cpg.coxa_limits}, femur {cpg.femur_limits},
tibia {cpg.tibia_limits} rad).

**The robot must add its nominal posture** to these targets (as dcgait's simulator does),
then clip to the joint limits again and limit each step to {JOINT_VELOCITY} rad/s * dt. The
nominal posture (dcgait.kinematics.nominal_posture) is coxa = femur = 0 and, per leg i, tibia
psi_i = arccos(min_j L_j3 / L_i3) with L_i3 leg i's tibia length, so that every foot reaches
the depth of the shortest leg (0 on a symmetric robot).
"""

