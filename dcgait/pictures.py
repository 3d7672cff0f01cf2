"""Pictures of a gait, in simulation (the paper's Figs. 7-9): camera frames of a rollout, a
filmstrip of several gaits, an animated GIF, and the oscillators' limit cycles.

Each plays the real rollout (:meth:`dcgait.sim.World.run`) headless with PyBullet's
TinyRenderer, so a picture shows exactly what the reward measured.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import torch

from .cpg import NUM_PARAMS
from .robot import Morphology
from .sim import Terrain

__all__ = ["animate", "camera_frames", "filmstrip", "plot_limit_cycles"]


def camera_frames(morphology: Morphology, terrain: Terrain, params: torch.Tensor,
                  shots: set[int], config=None, seed: int = 1_000_000,
                  size: tuple[int, int] = (384, 256)) -> list[tuple[int, np.ndarray]]:
    """Play one rollout (:meth:`dcgait.sim.World.run`) and grab a headless TinyRenderer
    frame at each control step in ``shots`` (0: after settling), from a camera behind and
    above the robot that follows it; ``[(step, height x width x 3 uint8), ...]``."""
    from .sim import SimConfig, World, cpg_targets

    config = config or SimConfig()
    targets = cpg_targets(params.reshape(1, NUM_PARAMS), [seed], morphology, terrain, config)[0]
    world = World(morphology, terrain, config)
    p, c = world.p, world.client
    projection = p.computeProjectionMatrixFOV(60, size[0] / size[1], 0.01, 5, physicsClientId=c)
    frames = []

    def grab(k: int) -> None:
        if k not in shots:
            return
        body = p.getBasePositionAndOrientation(world.robot, physicsClientId=c)[0]
        view = p.computeViewMatrixFromYawPitchRoll(body, 0.6, 50, -25, 0, 2, physicsClientId=c)
        image = p.getCameraImage(*size, view, projection, renderer=p.ER_TINY_RENDERER,
                                 physicsClientId=c)[2]
        frames.append((k, np.reshape(image, (size[1], size[0], 4))[:, :, :3].astype(np.uint8)))

    try:
        world.run(np.asarray(targets), seed, on_step=grab)
    finally:
        world.close()
    return frames


def filmstrip(morphology: Morphology, terrain: Terrain, gaits: dict[str, torch.Tensor],
              path: Path, config=None, seed: int = 1_000_000, frames: int = 6,
              size: tuple[int, int] = (384, 256)) -> Path:
    """One row of headless TinyRenderer frames per gait, evenly spaced over the rollout."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .sim import SimConfig

    config = config or SimConfig()
    fig, axes = plt.subplots(len(gaits), frames, figsize=(3.2 * frames, 2.3 * len(gaits)),
                             squeeze=False)
    shots = set(np.linspace(0, config.steps, frames).astype(int).tolist())
    for row, (name, params) in enumerate(gaits.items()):
        col = -1
        for col, (k, image) in enumerate(camera_frames(morphology, terrain, params, shots,
                                                       config, seed, size)):
            ax = axes[row, col]
            ax.imshow(image)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_title(f"{k / config.control_hz:.1f} s", fontsize=8)
            if col == 0:
                ax.set_ylabel(name, fontsize=9)
        for ax in axes[row, col + 1:]:  # the rollout ended early: the robot fell
            ax.axis("off")
            ax.text(0.5, 0.5, "fell", ha="center", va="center", fontsize=11)
    faults = ", ".join(map(str, morphology.faults))
    fig.suptitle(f"{morphology.name}{f' ({faults})' if faults else ''}, "
                 f"{terrain.obstacle_height:.3f} m obstacles", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def animate(morphology: Morphology, terrain: Terrain, params: torch.Tensor, path: Path,
            config=None, seed: int = 1_000_000, fps: int = 15,
            size: tuple[int, int] = (384, 256)) -> Path:
    """An animated GIF of one rollout at ``fps`` frames per second of simulated time (real
    time when played), written atomically."""
    from PIL import Image

    from ._io import atomic_write_bytes
    from .sim import SimConfig

    config = config or SimConfig()
    every = max(1, config.control_hz // fps)
    frames = camera_frames(morphology, terrain, params, set(range(0, config.steps + 1, every)),
                           config, seed, size)
    images = [Image.fromarray(image).convert("P", palette=Image.ADAPTIVE, colors=128)
              for _, image in frames]
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=int(round(1000 * every / config.control_hz)), loop=0)
    atomic_write_bytes(Path(path), buffer.getvalue())
    return Path(path)


def plot_limit_cycles(params: torch.Tensor, path: Path, cpg=None, seconds: float = 3.0,
                      control_hz: int = 120, substeps: int = 4) -> Path:
    """The gait's oscillators: (x, y) limit cycles per leg and the swing phases over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .cpg import CPG
    from .robot import LEG_NAMES

    cpg = cpg or CPG()
    steps = int(seconds * control_hz)
    with torch.no_grad():  # at the simulator's integration rate, sampled at the control rate
        x, y = cpg.integrate(params.reshape(1, NUM_PARAMS).double(), steps * substeps,
                             1.0 / (control_hz * substeps))
    x, y = x[0, ::substeps].numpy(), y[0, ::substeps].numpy()
    t = np.arange(steps + 1) / control_hz
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.6))
    for i, leg in enumerate(LEG_NAMES):
        left.plot(x[steps // 2:, i], y[steps // 2:, i], label=leg)
        swing = y[:, i] > cpg.cy
        right.fill_between(t, i - 0.4, i + 0.4, where=swing, step="mid")
    left.set_xlabel("x (coxa, CPG units)"), left.set_ylabel("y (lift, CPG units)")
    left.set_title("limit cycles (second half of the rollout)", fontsize=9)
    left.legend(fontsize=7)
    right.set_yticks(range(6), LEG_NAMES)
    right.set_xlabel("time (s)")
    right.set_title("swing phases (y > c_y: foot lifted)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
