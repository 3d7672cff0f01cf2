r"""A repertoire of diverse gaits: MAP-Elites over the 48 CPG parameters (pyribs).

The behavior space is the six legs' duty factors :math:`d \in [0, 1]^6`
(:attr:`dcgait.sim.RolloutResult.duty_factors`, legs LF, LM, LB, RF, RM, RB). It is cut into
the Voronoi cells of ``cells`` centroids, placed by k-means over uniform samples of the cube
(CVT-MAP-Elites, Vassiliades et al. 2018): a grid of 6 dimensions has either too few levels
per leg to tell gaits apart or too many cells to fill (5 levels are 15,625 cells), while a CVT
spends any number of cells evenly. Each cell keeps its *elite*, the gait of the highest reward
whose descriptor falls in it; the repertoire is the set of elites.

Search runs in the unit cube :math:`u \in [0, 1]^{48}`, mapped to the paper's ranges by
:math:`p = lo + u \odot (hi - lo)` (:func:`dcgait.cpg.param_bounds`), so one mutation scale
fits all of a, b and K. Each iteration a Gaussian emitter (:math:`u' = u + \sigma\epsilon`) and
an iso+line emitter (:math:`u' = u_1 + \sigma_{iso}\epsilon + \sigma_{line}(u_2 - u_1)\epsilon'`,
Vassiliades & Mouret 2018) propose gaits around elites drawn uniformly from the archive
(``ribs.schedulers.Scheduler`` ask/tell).

**Confirmed elites.** Rollouts are noisy (per-rollout SD of the reward ~0.3), so an elite must
not be one lucky rollout. Every proposal is *screened* on one rollout; a proposal whose
screened reward would win its cell (an empty cell, or above the cell's elite) is *confirmed*
on ``confirm_rollouts - 1`` more seeds, and only then offered to the archive with the median
reward and the mean duty factors of all its ``confirm_rollouts`` rollouts. A proposal that
loses on its screen is offered with its screened values, which cannot win. An elite's
``rollouts`` records how many rollouts its reward is the median of.

**Seeds.** Rollout :math:`k` of a build (screens and confirmations alike, counted in the
order they run) uses seed :math:`50{,}000{,}000 + 10^6 \cdot seed + k`, apart from the GA's,
the library's and the studies' ranges (:mod:`dcgait.seeds`, :mod:`dcgait.plans`); judging a
repertoire on rollouts no build saw uses :func:`fresh_seeds` (59,000,000 and up).

**Checkpoints.** Every ``checkpoint_every`` iterations the archive (its elites in pyribs'
insertion order, which its uniform parent draws index), the random states of the archive and
emitters, and the rollout count are written atomically; a resumed build continues exactly
where it stopped, so it ends with the same archive as an uninterrupted one (same seed, CPU).
QD-score is :math:`\sum_{elites} (r - r_0)` with the offset :math:`r_0` = ``qd_score_offset``
below any reward a gait reaches on flat ground.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ._io import atomic_write
from .cpg import NUM_PARAMS, param_bounds, tripod_params
from .evaluators import Evaluator
from .robot import Morphology
from .sim import Terrain

FORMAT = "dcgait.repertoire"
CHECKPOINT_FORMAT = "dcgait.repertoire_checkpoint"
VERSION = 1
NUM_LEGS = 6
#: the first rollout seed of a build with seed 0; a build's seeds stay below the next one's
ROLLOUT_SEED_BASE = 50_000_000
SEEDS_PER_BUILD = 1_000_000
FRESH_SEED_BASE = 59_000_000
#: the shipped repertoires, ``repertoire_<robot>.npz`` (:meth:`Repertoire.shipped`)
DATA_DIR = Path(__file__).resolve().parent / "data"


def fresh_seeds(n: int, offset: int = 0) -> list[int]:
    """``n`` rollout seeds no repertoire build uses, from ``FRESH_SEED_BASE + offset``:
    choosing and judging elites after a build."""
    return [FRESH_SEED_BASE + offset + i for i in range(n)]


@dataclass(frozen=True)
class RepertoireConfig:
    """Settings of :class:`MapElites` (``conf/repertoire/default.yaml``).

    Attributes:
        rollouts: the budget: the build stops after the iteration that reaches it (screens
            and confirmations counted).
        cells: CVT centroids; ``samples``: uniform points their k-means clusters.
        batch_size: proposals per emitter per iteration.
        sigma: the Gaussian emitter's step, in units of each parameter's range.
        iso_sigma, line_sigma: the iso+line emitter's isotropic step and its step along the
            line between two elites.
        confirm_rollouts: rollouts behind every elite's reward (1 screen + the rest).
        seed: seeds the centroids, the initial gaits, the emitters and the rollout seeds.
        qd_score_offset: :math:`r_0` of the QD-score.
        checkpoint_every: iterations between checkpoints.
    """

    rollouts: int = 15_000
    cells: int = 2_000
    samples: int = 100_000
    batch_size: int = 32
    sigma: float = 0.1
    iso_sigma: float = 0.05
    line_sigma: float = 0.2
    confirm_rollouts: int = 3
    seed: int = 0
    qd_score_offset: float = -1.0
    checkpoint_every: int = 5

    def __post_init__(self) -> None:
        checks = {
            "rollouts": 1 <= self.rollouts < SEEDS_PER_BUILD,
            "cells": 2 <= self.cells <= self.samples,
            "samples": self.samples >= 2,
            "batch_size": self.batch_size >= 1,
            "sigma": self.sigma > 0,
            "iso_sigma": self.iso_sigma >= 0,
            "line_sigma": self.line_sigma >= 0,
            "confirm_rollouts": 1 <= self.confirm_rollouts <= 50,
            "seed": 0 <= self.seed < 9,
            "qd_score_offset": np.isfinite(self.qd_score_offset),
            "checkpoint_every": self.checkpoint_every >= 1,
        }
        expected = {"rollouts": f"in [1, {SEEDS_PER_BUILD})", "cells": "in [2, samples]",
                    "seed": "in 0..8 (each seed owns 1,000,000 rollout seeds below "
                            f"{FRESH_SEED_BASE:,})", "confirm_rollouts": "in 1..50"}
        for key, ok in checks.items():
            if not ok:
                raise ValueError(f"repertoire.{key}={getattr(self, key)!r}: expected "
                                 f"{expected.get(key, 'a positive number')}")

    def to_dict(self) -> dict:
        return asdict(self)

    def differs(self, other: RepertoireConfig) -> str | None:
        """The first setting other than the budget and checkpoint interval that differs."""
        for f in fields(self):
            if f.name not in ("rollouts", "checkpoint_every") and \
                    getattr(self, f.name) != getattr(other, f.name):
                return f.name
        return None


class RepertoireError(ValueError):
    """A repertoire file that does not validate; the message is one line naming the field."""


@dataclass
class Repertoire:
    """The elites of a MAP-Elites build, with where they come from.

    Attributes:
        params: ``N x 48`` float64 gaits (the paper's parameter vector).
        descriptors: ``N x 6`` float64 duty factors, the mean over each elite's rollouts.
        rewards: ``N`` float64 eq.-4 rewards, each the median over ``rollouts`` rollouts.
        rollouts: ``N`` int64: how many rollouts each reward rests on.
        cells: ``N`` int64: each elite's CVT cell, the centroid nearest its descriptor.
        centroids: ``cells x 6`` float64 CVT centroids.
        robot: the morphology's name; ``obstacle_height``: the terrain's.
        provenance: config, seed, git revision, and the build's summary
            (:func:`dcgait.provenance.provenance`).
    """

    params: torch.Tensor
    descriptors: torch.Tensor
    rewards: torch.Tensor
    rollouts: torch.Tensor
    cells: torch.Tensor
    centroids: torch.Tensor
    robot: str = ""
    obstacle_height: float = 0.0
    provenance: dict | None = None

    def __len__(self) -> int:
        return int(self.rewards.shape[0])

    @property
    def coverage(self) -> float:
        """Filled cells / cells."""
        return len(self) / int(self.centroids.shape[0])

    def qd_score(self, offset: float | None = None) -> float:
        """:math:`\\sum (r - r_0)` over the elites; ``offset`` defaults to the build's."""
        if offset is None:
            offset = (self.provenance or {}).get("repertoire", {}).get("qd_score_offset", -1.0)
        return float((self.rewards - offset).sum())

    def best(self, k: int = 1) -> torch.Tensor:
        """Indices of the ``k`` elites of the highest reward, best first (``k`` int64)."""
        return torch.argsort(self.rewards, descending=True, stable=True)[:k]

    def nearest(self, descriptor) -> torch.Tensor:
        """Index of the elite whose descriptor is nearest (Euclidean) to each query.

        Args:
            descriptor: ``6`` or ``M x 6`` duty factors.

        Returns:
            a 0-d or ``M`` int64 tensor of elite indices.
        """
        query = torch.as_tensor(descriptor, dtype=torch.float64)
        if query.shape[-1:] != (NUM_LEGS,) or query.ndim > 2:
            raise ValueError(f"descriptor: expected 6 or M x 6 duty factors, got shape "
                             f"{tuple(query.shape)}")
        if not len(self):
            raise ValueError("repertoire: it has no elites")
        nearest = torch.cdist(query.reshape(-1, NUM_LEGS), self.descriptors).argmin(dim=1)
        return nearest[0] if query.ndim == 1 else nearest

    # -- IO ------------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        """The file's fields (:meth:`save`)."""
        meta = {"robot": self.robot, "obstacle_height": float(self.obstacle_height),
                "provenance": self.provenance or {}}
        return {"format": np.array(FORMAT), "version": np.array(VERSION),
                "meta": np.array(json.dumps(meta)),
                "params": self.params.numpy(), "descriptors": self.descriptors.numpy(),
                "rewards": self.rewards.numpy(), "rollouts": self.rollouts.numpy(),
                "cells": self.cells.numpy(), "centroids": self.centroids.numpy()}

    def save(self, path: Path | str) -> Path:
        """Write a compressed ``.npz`` atomically (temporary file, then rename)."""
        arrays = self.arrays()
        return atomic_write(path, lambda f: np.savez_compressed(f, **arrays))

    @classmethod
    def shipped(cls, robot: str = "normal") -> Repertoire:
        """The repertoire shipped for a preset robot (``dcgait/data/repertoire_<robot>.npz``).

        Raises:
            RepertoireError: none is shipped for ``robot``, or it does not validate.
        """
        return cls.load(DATA_DIR / f"repertoire_{robot}.npz")

    @classmethod
    def load(cls, path: Path | str) -> Repertoire:
        """Read and validate a repertoire file.

        Raises:
            RepertoireError: one line naming the file and the first bad field.
        """
        path = Path(path)
        where = f"repertoire {path}"
        if not path.is_file():
            raise RepertoireError(f"{where}: no such file (build one with dcgait "
                                  f"build-repertoire)")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except Exception as e:  # zip, npy or pickle errors: the file is not ours or is cut
            raise RepertoireError(f"{where}: not a readable .npz file "
                                  f"({type(e).__name__})") from None
        return cls.from_arrays(arrays, where)

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], where: str = "repertoire",
                    ) -> Repertoire:
        """Validate the fields of a file (:meth:`arrays`) into a repertoire.

        Raises:
            RepertoireError: one line naming the first bad field.
        """
        def field(key: str) -> np.ndarray:
            if key not in arrays:
                raise RepertoireError(f"{where}: field {key!r} is missing")
            return arrays[key]

        if str(field("format")) != FORMAT:
            raise RepertoireError(f"{where}: field 'format' is {str(field('format'))!r}, "
                                  f"not {FORMAT!r}")
        if int(field("version")) != VERSION:
            raise RepertoireError(f"{where}: field 'version' is {int(field('version'))}; "
                                  f"this dcgait reads version {VERSION}")
        try:
            meta = json.loads(str(field("meta")))
            robot, height = str(meta["robot"]), float(meta["obstacle_height"])
            prov = dict(meta["provenance"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            raise RepertoireError(f"{where}: field 'meta' is not a JSON record with robot, "
                                  f"obstacle_height and provenance") from None
        centroids = _float_array(field("centroids"), (None, NUM_LEGS), "centroids", where)
        n = _float_array(field("rewards"), (None,), "rewards", where).shape[0]
        shapes = {"params": (n, NUM_PARAMS), "descriptors": (n, NUM_LEGS), "rewards": (n,)}
        values = {key: _float_array(field(key), shape, key, where)
                  for key, shape in shapes.items()}
        for key in ("rollouts", "cells"):
            value = field(key)
            if value.shape != (n,) or value.dtype.kind not in "iu":
                raise RepertoireError(f"{where}: field {key!r}: expected {n} integers, got "
                                      f"{value.dtype} of shape {value.shape}")
        rollouts, cells = field("rollouts").astype(np.int64), field("cells").astype(np.int64)
        lo, hi = (b.numpy() for b in param_bounds(torch.float64))
        bad = np.flatnonzero(((values["params"] < lo) | (values["params"] > hi)).any(axis=1))
        if bad.size:
            raise RepertoireError(f"{where}: field 'params': elite {bad[0]} is outside the "
                                  f"parameter ranges (dcgait.cpg.PARAM_RANGES)")
        if ((values["descriptors"] < 0) | (values["descriptors"] > 1)).any():
            raise RepertoireError(f"{where}: field 'descriptors': a duty factor is outside "
                                  f"[0, 1]")
        if (rollouts < 1).any():
            raise RepertoireError(f"{where}: field 'rollouts': every elite needs >= 1")
        if ((cells < 0) | (cells >= centroids.shape[0])).any() or \
                len(np.unique(cells)) != n:
            raise RepertoireError(f"{where}: field 'cells': expected distinct cells in "
                                  f"[0, {centroids.shape[0]})")
        if n:
            nearest = torch.cdist(torch.from_numpy(values["descriptors"]),
                                  torch.from_numpy(centroids)).argmin(dim=1).numpy()
            off = np.flatnonzero(nearest != cells)
            if off.size:
                raise RepertoireError(f"{where}: field 'cells': elite {off[0]}'s descriptor "
                                      f"lies in cell {nearest[off[0]]}, not {cells[off[0]]}")
        t = {key: torch.from_numpy(np.ascontiguousarray(v)) for key, v in values.items()}
        return cls(t["params"], t["descriptors"], t["rewards"], torch.from_numpy(rollouts),
                   torch.from_numpy(cells), torch.from_numpy(np.ascontiguousarray(centroids)),
                   robot, height, prov)


def _float_array(value: np.ndarray, shape: tuple, key: str, where: str) -> np.ndarray:
    """``value`` as finite float64 of ``shape`` (None: any length), or a one-line error."""
    if value.dtype.kind != "f" or value.ndim != len(shape) or any(
            want is not None and got != want for got, want in zip(value.shape, shape)):
        want = " x ".join("N" if s is None else str(s) for s in shape)
        raise RepertoireError(f"{where}: field {key!r}: expected floats of shape {want}, got "
                              f"{value.dtype} of shape {value.shape}")
    if not np.isfinite(value).all():
        raise RepertoireError(f"{where}: field {key!r} holds a non-finite value")
    return value.astype(np.float64)


class MapElites:
    """CVT-MAP-Elites over the CPG parameters with confirmed elites, checkpoint and resume.

    Args:
        evaluator: where the rollouts run (serial, pool or Ray:
            :meth:`~dcgait.evaluators.Evaluator.evaluate_descriptors`).
        morphology, terrain: the world the gaits are found for.
        config: the build's settings.
        checkpoint: written every ``checkpoint_every`` iterations and resumed from if present.
        log_dir: TensorBoard directory: coverage, QD-score, best and mean reward, per
            rollout spent.
        output: the repertoire file, rewritten with every checkpoint (so a build's progress
            is always readable).
        provenance: the record stored in the repertoire; the build adds its summary.
    """

    def __init__(self, evaluator: Evaluator, morphology: Morphology, terrain: Terrain,
                 config: RepertoireConfig, checkpoint: Path | str | None = None,
                 log_dir: Path | str | None = None, output: Path | str | None = None,
                 provenance: dict | None = None) -> None:
        self.evaluator, self.morphology, self.terrain = evaluator, morphology, terrain
        self.config = config
        self.checkpoint = Path(checkpoint) if checkpoint else None
        self.output = Path(output) if output else None
        self.log_dir = log_dir
        self.provenance = dict(provenance or {})
        self.lo, self.hi = (b.numpy() for b in param_bounds(torch.float64))
        self.spent = 0  # rollouts run so far
        self.iteration = 0
        self._t0 = time.monotonic()  # wall_s is the time since, over every resumed run
        self.history: list[dict] = []
        self.centroids: np.ndarray | None = None
        self.archive = self.scheduler = None
        self._confirmed = 0.0  # the last iteration's share of proposals confirmed

    # -- pyribs objects ------------------------------------------------------------------
    def _build(self, centroids: np.ndarray) -> None:
        from ribs.archives import CVTArchive
        from ribs.emitters import GaussianEmitter, IsoLineEmitter
        from ribs.schedulers import Scheduler

        cfg = self.config
        self.centroids = centroids
        self.archive = CVTArchive(
            solution_dim=NUM_PARAMS, centroids=centroids, ranges=[(0.0, 1.0)] * NUM_LEGS,
            qd_score_offset=cfg.qd_score_offset, seed=cfg.seed, dtype=np.float64,
            extra_fields={"rollouts": ((), np.int64)})
        bounds = [(0.0, 1.0)] * NUM_PARAMS
        rng = np.random.default_rng(cfg.seed)
        # the first ask, on an empty archive: uniform gaits, and the hand-designed tripod
        initial = rng.uniform(size=(2, cfg.batch_size, NUM_PARAMS))
        initial[0, 0] = (tripod_params().double().numpy() - self.lo) / (self.hi - self.lo)
        emitters = [
            GaussianEmitter(self.archive, sigma=cfg.sigma, initial_solutions=initial[0],
                            bounds=bounds, batch_size=cfg.batch_size, seed=cfg.seed + 1),
            IsoLineEmitter(self.archive, iso_sigma=cfg.iso_sigma, line_sigma=cfg.line_sigma,
                           initial_solutions=initial[1], bounds=bounds,
                           batch_size=cfg.batch_size, seed=cfg.seed + 2)]
        self.scheduler = Scheduler(self.archive, emitters)

    def _random_states(self) -> list:
        # pyribs has no state API: its archive draws parents and its emitters draw noise
        # with these generators
        return [self.archive._rng] + [e._rng for e in self.scheduler.emitters]

    # -- state ---------------------------------------------------------------------------
    def _elites(self) -> dict[str, np.ndarray]:
        """The archive's elites in its insertion order (parent draws index that order)."""
        data = self.archive.data(["solution", "objective", "measures", "index", "rollouts"],
                                 return_type="dict")
        return {key: np.asarray(value) for key, value in data.items()}

    def repertoire(self) -> Repertoire:
        """The elites so far, with the build's provenance and summary."""
        e = self._elites()
        params = self.lo + e["solution"] * (self.hi - self.lo)
        prov = {**self.provenance, "repertoire": self.config.to_dict(),
                "build": self.summary()}
        return Repertoire(torch.from_numpy(params), torch.from_numpy(e["measures"]),
                          torch.from_numpy(e["objective"]), torch.from_numpy(e["rollouts"]),
                          torch.from_numpy(e["index"].astype(np.int64)),
                          torch.from_numpy(self.centroids), self.morphology.name,
                          float(self.terrain.obstacle_height), prov)

    def summary(self) -> dict:
        """Rollouts spent, iterations, wall time and the archive's figures."""
        e = self._elites()
        rewards = e["objective"]
        return {"rollouts_spent": self.spent, "budget": self.config.rollouts,
                "finished": self.spent >= self.config.rollouts, "iterations": self.iteration,
                "wall_s": round(self.wall_s, 1), "elites": int(len(rewards)),
                "cells": int(self.centroids.shape[0]),
                "coverage": len(rewards) / self.centroids.shape[0],
                "qd_score": float((rewards - self.config.qd_score_offset).sum()),
                "best_reward": float(rewards.max()) if len(rewards) else None,
                "mean_reward": float(rewards.mean()) if len(rewards) else None,
                "morphology": self.morphology.name,
                "obstacle_height": float(self.terrain.obstacle_height)}

    @property
    def wall_s(self) -> float:
        """Seconds spent building, summed over the runs that resumed it."""
        return time.monotonic() - self._t0

    def _save(self) -> Repertoire:
        """Checkpoint and output written; the repertoire as written (its wall time
        included, so the file and what :meth:`run` returns are one record)."""
        repertoire = self.repertoire()
        if self.checkpoint is not None:
            e = self._elites()
            state = {"config": self.config.to_dict(), "spent": self.spent,
                     "iteration": self.iteration, "wall_s": self.wall_s, "history": self.history,
                     "morphology": self.morphology.name,
                     "obstacle_height": float(self.terrain.obstacle_height),
                     "random_states": [g.bit_generator.state for g in self._random_states()]}
            arrays = {"format": np.array(CHECKPOINT_FORMAT), "state": np.array(json.dumps(state)),
                      "centroids": self.centroids, **{f"elite_{k}": v for k, v in e.items()}}
            atomic_write(self.checkpoint, lambda f: np.savez_compressed(f, **arrays))
        if self.output is not None:
            repertoire.save(self.output)
        return repertoire

    def _resume(self) -> bool:
        if self.checkpoint is None or not self.checkpoint.exists():
            return False
        where = f"repertoire checkpoint {self.checkpoint}"
        try:
            with np.load(self.checkpoint, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
            if str(arrays["format"]) != CHECKPOINT_FORMAT:
                raise ValueError
            state = json.loads(str(arrays["state"]))
        except Exception:  # a truncated or foreign file: say which and how to fix it
            raise ValueError(f"{where}: unreadable or not a repertoire checkpoint; delete "
                             f"it to start over") from None
        recorded = RepertoireConfig(**state["config"])
        key = recorded.differs(self.config)
        if key is not None:
            raise ValueError(f"{where}: it was written with repertoire.{key}="
                             f"{getattr(recorded, key)!r}, not {getattr(self.config, key)!r}; "
                             f"delete it or use the settings it was made with")
        world = (state["morphology"], state["obstacle_height"])
        if world != (self.morphology.name, float(self.terrain.obstacle_height)):
            raise ValueError(f"{where}: it is a build for robot {world[0]} at obstacle height "
                             f"{world[1]}; delete it or set another checkpoint path")
        self._build(arrays["centroids"])
        # one at a time, in the recorded order: the archive's parent draws index that order
        for i in range(arrays["elite_objective"].shape[0]):
            self.archive.add_single(arrays["elite_solution"][i], arrays["elite_objective"][i],
                                    arrays["elite_measures"][i],
                                    rollouts=arrays["elite_rollouts"][i])
        for generator, saved in zip(self._random_states(), state["random_states"]):
            generator.bit_generator.state = saved
        self.spent, self.iteration = int(state["spent"]), int(state["iteration"])
        self._t0 = time.monotonic() - float(state["wall_s"])
        self.history = list(state["history"])
        return True

    # -- run -----------------------------------------------------------------------------
    def run(self, progress: bool = True) -> Repertoire:
        """Build (or resume) until ``config.rollouts`` rollouts are spent; the repertoire."""
        from ribs.archives import k_means_centroids

        cfg = self.config
        self._t0 = time.monotonic()
        if not self._resume():
            centroids, _ = k_means_centroids(centroids=cfg.cells,
                                             ranges=[(0.0, 1.0)] * NUM_LEGS,
                                             samples=cfg.samples, seed=cfg.seed)
            self._build(centroids)
        start = self.iteration
        writer = None
        if self.log_dir is not None:
            from torch.utils.tensorboard import SummaryWriter

            # a resumed build rewrites what it logged after its last checkpoint
            writer = SummaryWriter(str(self.log_dir), purge_step=self.spent or None)
        bar = tqdm(total=cfg.rollouts, initial=min(self.spent, cfg.rollouts), unit="rollout",
                   desc=f"repertoire {self.morphology.name}", disable=not progress)
        try:
            while self.spent < cfg.rollouts:
                before = self.spent
                self._iterate()
                self.iteration += 1
                entry = self._log(writer)
                bar.update(min(self.spent, cfg.rollouts) - min(before, cfg.rollouts))
                bar.set_postfix(cov=f"{entry['coverage']:.3f}", best=f"{entry['best']:.3f}")
                if self.iteration % cfg.checkpoint_every == 0:
                    self._save()
        finally:
            bar.close()
            if writer is not None:
                writer.close()
        if self.iteration > start:  # a build already past a smaller budget keeps its files
            return self._save()
        return self.repertoire()

    def _rollouts(self, units: np.ndarray, repeats: int) -> tuple[np.ndarray, np.ndarray]:
        """``repeats`` rollouts of each gait (``n x 48`` in the unit cube), each on the next
        seed of the build: rewards ``n x repeats`` and duty factors ``n x repeats x 6``."""
        n = units.shape[0]
        params = torch.from_numpy(self.lo + units * (self.hi - self.lo))
        first = ROLLOUT_SEED_BASE + SEEDS_PER_BUILD * self.config.seed + self.spent
        seeds = list(range(first, first + n * repeats))
        self.spent += len(seeds)
        rewards, duty = self.evaluator.evaluate_descriptors(
            self.morphology, self.terrain, params.repeat_interleave(repeats, dim=0), seeds)
        rewards = torch.nan_to_num(rewards, nan=-np.inf).numpy()
        return rewards.reshape(n, repeats), duty.numpy().reshape(n, repeats, NUM_LEGS)

    def _iterate(self) -> None:
        """One ask/tell: screen every proposal, confirm those that would win their cell."""
        units = self.scheduler.ask()
        screen, duty = self._rollouts(units, 1)
        objective, measures = screen[:, 0].copy(), duty[:, 0].copy()
        rollouts = np.ones(len(units), dtype=np.int64)
        incumbent = self.archive.retrieve(measures)[1]["objective"]  # NaN in an empty cell
        wins = np.flatnonzero(np.isnan(incumbent) | (objective > incumbent))
        extra = self.config.confirm_rollouts - 1
        if wins.size and extra:
            more, more_duty = self._rollouts(units[wins], extra)
            objective[wins] = np.median(np.concatenate([screen[wins], more], axis=1), axis=1)
            measures[wins] = np.concatenate([duty[wins], more_duty], axis=1).mean(axis=1)
            rollouts[wins] += extra
        self.scheduler.tell(objective, measures, rollouts=rollouts)
        self._confirmed = len(wins) / len(units)

    def _log(self, writer) -> dict:
        rewards = self.archive.data("objective")
        entry = {"iteration": self.iteration, "rollouts": self.spent,
                 "coverage": len(rewards) / self.centroids.shape[0],
                 "qd_score": float((rewards - self.config.qd_score_offset).sum()),
                 "best": float(rewards.max()), "mean": float(rewards.mean()),
                 "confirmed": self._confirmed}
        self.history.append(entry)
        if writer is not None:
            for key in ("coverage", "qd_score", "best", "mean", "confirmed"):
                tag = {"best": "best_reward", "mean": "mean_reward",
                       "confirmed": "confirmed_fraction"}.get(key, key)
                writer.add_scalar(f"repertoire/{tag}", entry[key], self.spent)
        return entry
