r"""PyBullet rollouts of a CPG gait over obstacle terrain, scored by the paper's eq. 4.

A rollout places the robot at the origin in its nominal posture, lets it settle for
``settle`` seconds holding the CPG's first targets, then plays the CPG's joint targets by
position control for ``duration`` seconds. The first ``startup`` seconds of the gait are the
coupling's transient from random phases; the reward scores the body's displacement in the
world frame over the rest, the gait itself:

.. math:: \mathrm{Reward}(x_{dist}, y_{dist}) = y_{dist} - 0.5\sqrt{|x_{dist}|} \qquad (4)

The CPG is open loop, so its whole trajectory is integrated before the physics starts, in one
batched call for many rollouts at once (:func:`cpg_targets`); the per-step work left to the
controller is one motor command per control period.

The paper's "8 simulations" of one parameter set differ only by their seed, which draws
(:func:`perturbation`): each oscillator's initial phase on its cycle (uniform in
:math:`[0, 2\pi)`, so that a coordinated gait is the coupling's doing, not the start's), a
shift of every obstacle row along +Y (uniform within ``±jitter`` m) and the ground's
friction coefficient (uniform in ``[friction - friction_band, friction]``).

A rollout in which the body tips by more than 60 degrees, leaves the finite range or produces
non-finite state is stopped and marked ``fell=True`` with reward :data:`FELL_REWARD`.

The rollout's behavior descriptor is the six legs' *duty factors*: the fraction of the scored
window's control steps after which the leg's foot touches the ground or an obstacle
(a PyBullet contact point of the foot link carrying a normal force), in leg order LF, LM, LB,
RF, RM, RB. A missing leg has no foot, so its duty factor is 0.
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import sys
import tempfile
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from ._io import atomic_write_text
from .cpg import CPG, cycle_point, validate_params
from .kinematics import nominal_posture
from .robot import JOINT_EFFORT, JOINT_VELOCITY, NUM_JOINTS, Morphology, joint_names, render_urdf

#: Reward given to a rollout that fell, flipped or went non-finite: below anything a walking
#: gait scores in a default rollout and finite, so that medians and GA ranks stay defined.
FELL_REWARD = -1.0
#: Tip limit: the body's up axis must keep a world-z component of at least cos(60 deg).
MIN_UPRIGHT = 0.5
MAX_OBSTACLE_HEIGHT = 0.1
#: Holding torque of a locked joint, in units of JOINT_EFFORT: a seized joint does not yield.
LOCKED_BRAKE = 10.0


def reward(x_dist: float, y_dist: float) -> float:
    """Eq. 4: forward progress along +Y minus half the square root of the sideways drift."""
    return y_dist - 0.5 * math.sqrt(abs(x_dist))


@dataclass(frozen=True)
class Terrain:
    """Flat ground with rows of box obstacles across the walking direction.

    Args:
        obstacle_height: height of every row, metres in ``[0, 0.1]``; 0 is flat ground.
        first_row: +Y position of the first row's near edge, metres (the robot starts at 0).
        spacing: distance between consecutive rows' near edges, metres.
        depth: extent of a row along +Y, metres.
        width: extent of a row along X, metres (wide enough that the robot cannot walk round).
        rows: number of rows.
        friction: ground and obstacle friction coefficient (the top of the seeded band).
        friction_band: the seeded friction is uniform in ``[friction - band, friction]``.
        jitter: each row's seeded shift along +Y is uniform in ``[-jitter, jitter]`` m.
    """

    obstacle_height: float = 0.0
    first_row: float = 0.2
    spacing: float = 0.25
    depth: float = 0.05
    width: float = 2.0
    rows: int = 8
    friction: float = 1.0
    friction_band: float = 0.2
    jitter: float = 0.02

    def __post_init__(self) -> None:
        h = self.obstacle_height
        if not (isinstance(h, (int, float)) and math.isfinite(h) and 0 <= h <= MAX_OBSTACLE_HEIGHT):
            raise ValueError(f"terrain.obstacle_height={h!r}: expected metres in "
                             f"[0, {MAX_OBSTACLE_HEIGHT}]")
        for name in ("first_row", "spacing", "depth", "width", "friction"):
            if not getattr(self, name) > 0:
                raise ValueError(f"terrain.{name}={getattr(self, name)!r}: expected > 0")
        if not 0 <= self.friction_band < self.friction:
            raise ValueError(f"terrain.friction_band={self.friction_band!r}: expected in "
                             f"[0, friction)")
        if self.rows < 0 or self.jitter < 0:
            raise ValueError("terrain.rows and jitter must be >= 0")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SimConfig:
    """Rollout settings (``conf/sim/default.yaml``).

    Args:
        duration: seconds of gait after settling.
        startup: the first seconds of the gait, not scored (the coupling's transient).
        settle: seconds holding the first targets before the gait starts.
        control_hz: motor-command rate; the CPG's targets are sampled at this rate.
        cpg_substeps: RK4 steps of the CPG per control period.
        physics_hz: PyBullet step rate (a multiple of ``control_hz``).
        solver_iterations: PyBullet's constraint-solver iterations per step.
        position_gain: PyBullet's position-control gain of every joint.
        cpg: keyword arguments of :class:`dcgait.cpg.CPG`.
    """

    duration: float = 3.5
    startup: float = 1.0
    settle: float = 0.25
    control_hz: int = 120
    cpg_substeps: int = 2
    physics_hz: int = 240
    solver_iterations: int = 20
    position_gain: float = 0.5
    cpg: tuple = ()

    def __post_init__(self) -> None:
        if self.physics_hz % self.control_hz:
            raise ValueError(f"sim.physics_hz={self.physics_hz} must be a multiple of "
                             f"sim.control_hz={self.control_hz}")
        if self.cpg_substeps < 1:
            raise ValueError(f"sim.cpg_substeps={self.cpg_substeps}: expected >= 1")
        if not self.duration > 0 or self.settle < 0:
            raise ValueError("sim.duration must be > 0 and sim.settle >= 0")
        if not 0 <= self.startup < self.duration:
            raise ValueError(f"sim.startup={self.startup}: expected in [0, sim.duration)")
        object.__setattr__(self, "cpg", tuple(sorted(dict(self.cpg).items())))

    @property
    def steps(self) -> int:
        """Control steps of the gait."""
        return int(round(self.duration * self.control_hz))

    @property
    def startup_steps(self) -> int:
        """Control steps of the unscored start-up."""
        return int(round(self.startup * self.control_hz))

    def make_cpg(self) -> CPG:
        return CPG(**dict(self.cpg))

    def scripted_cpg(self):
        """The TorchScript CPG (about twice as fast as eager on small batches), cached."""
        return _scripted_cpg(self.cpg)


@functools.lru_cache(maxsize=4)
def _scripted_cpg(constants: tuple):
    with warnings.catch_warnings():  # TorchScript is deprecated but still the fast path here
        warnings.simplefilter("ignore", DeprecationWarning)
        return torch.jit.script(CPG(**dict(constants)))


@dataclass(frozen=True)
class Perturbation:
    """The seeded differences between the simulations of one parameter set."""

    phase: tuple[float, ...]
    row_shift: tuple[float, ...]
    friction: float


def perturbation(seed: int, terrain: Terrain) -> Perturbation:
    """Draw the perturbation of rollout ``seed`` (independent of everything else)."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=6)
    shift = rng.uniform(-terrain.jitter, terrain.jitter, size=terrain.rows)
    friction = terrain.friction - rng.uniform(0.0, terrain.friction_band)
    return Perturbation(tuple(phase.tolist()), tuple(shift.tolist()), float(friction))


@dataclass(frozen=True)
class RolloutResult:
    """Outcome of one rollout.

    Attributes:
        x_dist, y_dist: body displacement in the world frame over the scored window (after
            ``startup``), metres, until the fall if any.
        reward: eq. 4, or :data:`FELL_REWARD` if ``fell``.
        fell: the body tipped past 60 degrees or the state went non-finite.
        seed: the rollout's seed.
        time: simulated seconds of gait before the end or the fall.
        duty_factors: 6 fractions (legs LF, LM, LB, RF, RM, RB) of the scored window's
            control steps in which the foot touched the ground, until the fall if any (all 0
            when the robot fell before the window began).
    """

    x_dist: float
    y_dist: float
    reward: float
    fell: bool
    seed: int
    time: float
    duty_factors: tuple[float, ...] = (0.0,) * 6


def cpg_targets(params: torch.Tensor, seeds: list[int], morphology: Morphology,
                terrain: Terrain, config: SimConfig) -> np.ndarray:
    """Joint targets of many rollouts in one batched CPG integration.

    Args:
        params: ``N x 48`` parameter vectors inside the paper's ranges.
        seeds: ``N`` rollout seeds (they draw the initial CPG phases).

    Raises:
        ValueError: naming the first parameter out of range or not finite.

    Returns:
        ``N x (steps + 1) x 18`` float64 radians, nominal posture included, clipped to the
        morphology's joint limits (a locked joint's target is its locked angle).
    """
    params = torch.as_tensor(params, dtype=torch.float64)
    validate_params(params)
    params = params.reshape(-1, 48)
    if len(seeds) != params.shape[0]:
        raise ValueError(f"got {params.shape[0]} parameter vectors but {len(seeds)} seeds")
    cpg = config.scripted_cpg()
    start = torch.tensor([[cycle_point(theta, cpg.n) for theta in perturbation(s, terrain).phase]
                          for s in seeds], dtype=torch.float64)  # N x 6 x (u, v)
    with torch.no_grad():
        sub = config.cpg_substeps
        x, y = cpg.integrate(params, config.steps * sub, 1.0 / (config.control_hz * sub),
                             start[..., 0], start[..., 1])
        targets = cpg.joint_targets(x[:, ::sub].contiguous(), y[:, ::sub].contiguous())
        targets = targets + nominal_posture(morphology.lengths()).reshape(NUM_JOINTS)
        # per-joint limits: a locked joint's lower = upper = its angle, so its target is that
        limits = morphology.joint_limits().reshape(NUM_JOINTS, 2)
        targets = torch.minimum(torch.maximum(targets, limits[:, 0]), limits[:, 1])
        targets = slew_limit(targets, JOINT_VELOCITY / config.control_hz)
    return targets.numpy()


def slew_limit(targets: torch.Tensor, max_step: float) -> torch.Tensor:
    """Limit how far each joint target moves per control step (``N x T x 18``).

    The joints' velocity limit (the URDF's ``velocity``) applied to the commands: strongly
    coupled CPGs can switch their outputs between extremes at the control rate, and position
    control would follow with unbounded joint speeds, letting the robot skate on impulsive
    friction — a simulator exploit, not a gait.
    """
    out = [targets[:, 0]]
    for k in range(1, targets.shape[1]):
        out.append(out[-1] + torch.clamp(targets[:, k] - out[-1], -max_step, max_step))
    return torch.stack(out, dim=1)


def urdf_path(morphology: Morphology, directory: Path | None = None) -> Path:
    """A cached URDF file for ``morphology``, named by its content.

    PyBullet caches files by path, so each distinct robot must get a distinct path.
    """
    text = render_urdf(morphology)
    digest = hashlib.sha1(text.encode()).hexdigest()[:16]
    directory = Path(directory or Path(tempfile.gettempdir()) / "dcgait_urdf")
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{morphology.name}_{digest}.urdf"
    if not path.exists():
        atomic_write_text(path, text)  # pool workers race to write the same robot
    return path


def initial_posture(morphology: Morphology) -> torch.Tensor:
    """Joint angles a rollout starts from, ``6 x 3``: the nominal posture, with every locked
    joint at its locked angle."""
    limits = morphology.joint_limits()
    return torch.minimum(torch.maximum(nominal_posture(morphology.lengths()), limits[..., 0]),
                         limits[..., 1])


def foot_depth(morphology: Morphology, posture: torch.Tensor) -> float:
    r"""Depth of the lowest foot tip below the coxa joints in ``posture`` (``6 x 3``), metres.

    In the leg frame the foot tip's height is :math:`L_2 \sin q_2 - L_3 \cos(q_2 + q_3)`
    (femur and tibia pitch about :math:`-y`, the tibia hanging down at zero), with the links
    as built (:meth:`~dcgait.robot.Morphology.built_lengths`); a missing leg has no foot.
    """
    lengths = morphology.built_lengths()
    femur, tibia = posture[:, 1], posture[:, 2]
    height = lengths[:, 1] * torch.sin(femur) - lengths[:, 2] * torch.cos(femur + tibia)
    present = ~torch.tensor(morphology.missing_legs)
    return float((-height[present]).max())


class World:
    """One PyBullet DIRECT client holding one robot on one terrain.

    The world is loaded once; every rollout restores the saved initial state, applies its
    perturbation and re-issues the motor commands, so a rollout's result depends only on its
    inputs, not on what ran before in this world.
    """

    def __init__(self, morphology: Morphology, terrain: Terrain, config: SimConfig) -> None:
        p = _pybullet()
        self.p, self.morphology, self.terrain, self.config = p, morphology, terrain, config
        self.client = p.connect(p.DIRECT)
        c = self.client
        p.setPhysicsEngineParameter(fixedTimeStep=1.0 / config.physics_hz,
                                    numSolverIterations=config.solver_iterations,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        self.ground = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c),
                                        physicsClientId=c)
        self.rows: list[int] = []
        if terrain.obstacle_height > 0:
            half = [terrain.width / 2, terrain.depth / 2, terrain.obstacle_height / 2]
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
            for k in range(terrain.rows):
                self.rows.append(p.createMultiBody(
                    0, shape, basePosition=self._row_position(k, 0.0), physicsClientId=c))
        posture = initial_posture(morphology)
        spawn = [0, 0, foot_depth(morphology, posture) + 0.002]
        self.robot = p.loadURDF(str(urdf_path(morphology)), spawn,
                                flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        index = {p.getJointInfo(self.robot, j, physicsClientId=c)[1].decode(): j
                 for j in range(p.getNumJoints(self.robot, physicsClientId=c))}
        # a missing leg's femur and tibia joints are not in the URDF: command the rest
        self.columns = [k for k, name in enumerate(joint_names()) if name in index]
        self.joints = [index[joint_names()[k]] for k in self.columns]
        #: foot link per leg (a fixed joint's index is its child link's), None where missing
        self.feet = [index.get(f"leg{i}_foot_joint") for i in range(6)]
        p.changeDynamics(self.robot, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
                         physicsClientId=c)
        for j, k in zip(self.joints, self.columns):
            p.resetJointState(self.robot, j, float(posture.reshape(NUM_JOINTS)[k]),
                              physicsClientId=c)
        self.state = p.saveState(physicsClientId=c)
        # a weak joint's motor gives its fraction of the effort, a passive joint's (and a
        # missing leg's stump's) none, so it swings freely; a locked joint is a brake
        forces = JOINT_EFFORT * morphology.actuation()[..., 0]
        for f in morphology.faults:
            if f.locked is not None:
                forces[f.index] = LOCKED_BRAKE * JOINT_EFFORT
        self.forces = forces.reshape(NUM_JOINTS)[self.columns].tolist()
        self.gains = [config.position_gain] * len(self.joints)

    def _row_position(self, k: int, shift: float) -> list[float]:
        t = self.terrain
        return [0.0, t.first_row + k * t.spacing + t.depth / 2 + shift, t.obstacle_height / 2]

    def close(self) -> None:
        if self.client is not None:
            self.p.disconnect(physicsClientId=self.client)
            self.client = None

    def command(self, targets) -> None:
        """Send the 18 joint targets (radians, :func:`~dcgait.robot.joint_names` order) to the
        motors of the joints the robot has."""
        if len(self.columns) < NUM_JOINTS:
            targets = [targets[k] for k in self.columns]
        self.p.setJointMotorControlArray(self.robot, self.joints, self.p.POSITION_CONTROL,
                                         targetPositions=targets, forces=self.forces,
                                         positionGains=self.gains, physicsClientId=self.client)

    def reset(self, perturb: Perturbation) -> None:
        p, c = self.p, self.client
        p.restoreState(self.state, physicsClientId=c)
        for k, body in enumerate(self.rows):
            p.resetBasePositionAndOrientation(body, self._row_position(k, perturb.row_shift[k]),
                                              [0, 0, 0, 1], physicsClientId=c)
        for body in [self.ground, *self.rows]:
            p.changeDynamics(body, -1, lateralFriction=perturb.friction, physicsClientId=c)

    def feet_in_contact(self) -> list[bool]:
        """Per leg, whether its foot touches anything (the ground or an obstacle) with a
        normal force, from the contact points of the last simulation step."""
        links = set()
        for point in self.p.getContactPoints(bodyA=self.robot, physicsClientId=self.client):
            # point: (flag, bodyA, bodyB, linkA, linkB, ..., normal force at [9])
            if point[9] > 0.0:
                links.add(point[3] if point[1] == self.robot else point[4])
        return [foot is not None and foot in links for foot in self.feet]

    def run(self, targets: np.ndarray, seed: int, on_step=None) -> RolloutResult:
        """Play ``targets`` (``(steps + 1) x 18``) from the initial state under ``seed``;
        ``on_step(k)``, if given, is called after the settling (``k = 0``) and after each
        control step ``k`` (e.g. to grab a camera frame)."""
        p, c, cfg = self.p, self.client, self.config
        self.reset(perturbation(seed, self.terrain))
        substeps = cfg.physics_hz // cfg.control_hz
        first = targets[0].tolist()
        for _ in range(int(round(cfg.settle * cfg.physics_hz))):
            self.command(first)
            p.stepSimulation(physicsClientId=c)
        pos = start = p.getBasePositionAndOrientation(self.robot, physicsClientId=c)[0]
        if on_step is not None:
            on_step(0)
        fell, time = False, 0.0
        stance, scored = np.zeros(6), 0
        for k in range(1, targets.shape[0]):
            if k - 1 == cfg.startup_steps:
                start = pos
            self.command(targets[k].tolist())
            for _ in range(substeps):
                p.stepSimulation(physicsClientId=c)
            pos, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=c)
            time = k / cfg.control_hz
            if k > cfg.startup_steps:
                stance += self.feet_in_contact()
                scored += 1
            if on_step is not None:
                on_step(k)
            upright = 1.0 - 2.0 * (orn[0] * orn[0] + orn[1] * orn[1])
            if not (upright >= MIN_UPRIGHT and all(map(math.isfinite, pos))
                    and abs(pos[2]) < 10.0):
                fell = True
                break
        x_dist, y_dist = pos[0] - start[0], pos[1] - start[1]
        if not (math.isfinite(x_dist) and math.isfinite(y_dist)):
            x_dist, y_dist, fell = 0.0, 0.0, True
        score = FELL_REWARD if fell else reward(x_dist, y_dist)
        duty = tuple((stance / max(scored, 1)).tolist())
        return RolloutResult(float(x_dist), float(y_dist), float(score), fell, int(seed), time,
                             duty)


def _pybullet():
    """``import pybullet`` without the build-time banner it writes to stderr when first
    imported (every pool worker would print it)."""
    if "pybullet" not in sys.modules:
        sys.stderr.flush()
        saved = os.dup(2)
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 2)
                import pybullet  # noqa: F401

                sys.stderr.flush()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
    return sys.modules["pybullet"]


def rollout(morphology: Morphology, terrain: Terrain, params, seed: int = 0,
            config: SimConfig | None = None) -> RolloutResult:
    """Simulate one parameter set (``48``) under one seed in a fresh world."""
    config = config or SimConfig()
    targets = cpg_targets(torch.as_tensor(params, dtype=torch.float64).reshape(1, 48), [seed],
                          morphology, terrain, config)
    world = World(morphology, terrain, config)
    try:
        return world.run(targets[0], seed)
    finally:
        world.close()
