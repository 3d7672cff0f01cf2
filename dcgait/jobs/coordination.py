"""How fast the coupling sets the coordination: relative phases from random starts.

    dcgait coordination                         # into the Hydra run directory
    dcgait coordination hydra.run.dir=results/coordination

Integrates the CPG at the simulator's rate from the simulator's seeded uniform phases for
three couplings — the tripod (:data:`dcgait.cpg.TRIPOD_K`), the side pattern (left legs
against right legs) and no coupling — and writes ``coordination.png`` (each pattern's
phase error over time) and ``coordination.md`` (the share of starts within the tolerance
at 0.5, 1 and 2 s).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dcgait._io import atomic_write_text
from dcgait.cpg import TRIPOD_K, TRIPODS, cycle_point, pack_params, pattern_error
from dcgait.jobs._cli import exit_on_user_error, sim_config
from dcgait.sim import Terrain, perturbation

SIDES_K = [[0.0 if i == j else (1.0 if (i < 3) == (j < 3) else -1.0) for j in range(6)]
           for i in range(6)]
TRIPOD = [0.0 if leg in TRIPODS[0] else math.pi for leg in range(6)]
SIDES = [0.0] * 3 + [math.pi] * 3
#: (label, coupling, the pattern it should form)
COUPLINGS = [("tripod K", TRIPOD_K, TRIPOD), ("side K", SIDES_K, SIDES),
             ("K = 0 (tripod pattern)", [[0.0] * 6] * 6, TRIPOD)]


log = logging.getLogger("dcgait.coordination")


@hydra.main(config_path="../conf", config_name="coordination", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sim = sim_config(cfg)
    cpg = sim.make_cpg()
    dt = 1.0 / (sim.control_hz * sim.cpg_substeps)
    seeds = range(cfg.first_seed, cfg.first_seed + cfg.seeds)
    start = torch.tensor([[cycle_point(t, cpg.n) for t in perturbation(s, Terrain()).phase]
                          for s in seeds], dtype=torch.float64)
    steps = round(cfg.seconds / dt)
    time = torch.arange(steps + 1) * dt
    fig, axes = plt.subplots(1, len(COUPLINGS), figsize=(12, 3.4), sharey=True)
    rows = ["| coupling | " + " | ".join(f"formed at {t} s" for t in (0.5, 1.0, 2.0)) + " |",
            "|---|---|---|---|"]
    for ax, (label, coupling, pattern) in zip(axes, COUPLINGS):
        params = pack_params(torch.full((len(seeds), 6), 3.0, dtype=torch.float64),
                             torch.full((len(seeds), 6), 0.6, dtype=torch.float64),
                             torch.tensor([coupling] * len(seeds), dtype=torch.float64))
        with torch.no_grad():
            x, y = cpg.integrate(params, steps, dt, start[..., 0], start[..., 1])
        error = pattern_error(x, y, params, torch.tensor(pattern), cpg.cx, cpg.cy)  # seeds x T
        shares = [float((error[:, round(t / dt)] < cfg.tolerance).double().mean())
                  for t in (0.5, 1.0, 2.0) if round(t / dt) <= steps]
        rows.append(f"| {label} | " + " | ".join(f"{s:.0%}" for s in shares) + " |")
        ax.plot(time, error.T.numpy(), color="tab:blue", alpha=0.25, lw=0.8)
        ax.axhline(cfg.tolerance, color="k", ls="--", lw=0.8, label=f"{cfg.tolerance} rad")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("time from a random start (s)")
    axes[0].set_ylabel("largest relative-phase error (rad)")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{len(seeds)} seeded uniform starts, lam = {cpg.lam}, s = {cpg.saturation}",
                 fontsize=9)
    fig.tight_layout()
    out = Path(HydraConfig.get().runtime.output_dir)
    fig.savefig(out / "coordination.png", dpi=110)
    plt.close(fig)
    atomic_write_text(out / "coordination.md", "\n".join(rows) + "\n")
    log.info("\n".join(rows))
    log.info(f"wrote {out / 'coordination.png'}")


if __name__ == "__main__":
    main()
