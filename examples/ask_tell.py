"""The ask/tell loop with a reward from your own code: a toy "robot" stands in for a rollout
on hardware or in your own simulator.

    python examples/ask_tell.py

The prior is an IT&E-style map of 2,000 random gaits, each with the toy's reward for the
intact robot as its "simulated" reward. The robot the loop adapts to is damaged: every gait
whose ninth parameter is above the toy's optimum loses 0.4, which the map does not know.
Each trial is one noisy evaluation (SD 0.1); the loop recommends the tried gait with the
highest posterior mean and stops by IT&E's rule or after 12 trials.
"""

from __future__ import annotations

import torch

from dcgait.adapt import Adaptation, ITEPrior
from dcgait.cpg import param_bounds

lo, hi = param_bounds()
optimum = lo + 0.6 * (hi - lo)
noise = torch.Generator().manual_seed(0)


def expected_reward(params: torch.Tensor, damaged: bool = True) -> float:
    """The toy robot's reward for a gait without noise (1 at the optimum)."""
    distance = float(((params - optimum) / (hi - lo)).norm()) / 48 ** 0.5
    return 1.0 - 3.0 * distance - (0.4 if damaged and params[8] > optimum[8] else 0.0)


def my_robot(params: torch.Tensor) -> float:
    """One trial on the damaged robot: replace this with your rollout or hardware run."""
    return expected_reward(params) + 0.1 * float(torch.randn((), generator=noise))


def duty_factors(params: torch.Tensor) -> torch.Tensor:
    """A stand-in behaviour descriptor in [0, 1]^6 (a real robot measures its feet)."""
    return ((params - lo) / (hi - lo))[0::8]


gaits = lo + (hi - lo) * torch.rand(2000, 48, generator=noise, dtype=torch.float64)
prior = ITEPrior(gaits, torch.stack([duty_factors(g) for g in gaits]),
                 torch.tensor([expected_reward(g, damaged=False) for g in gaits]))
loop = Adaptation(prior, noise_sd=0.1, max_trials=12, seed=0)
while not loop.done:
    gait = loop.ask()
    reward = my_robot(gait.params)
    loop.tell(gait, reward, duty_factors(gait.params))
    best = loop.best()
    print(f"trial {len(loop.trials):2d}  {gait.label:22s}  reward {reward:6.3f}   recommended "
          f"{best.label} (posterior mean {float(loop.predict([best])[0]):.3f})")
best = loop.best()
print(f"stopped ({loop.stop_reason}): {best.label}, expected reward on the damaged robot "
      f"{expected_reward(best.params):.3f}; the map's best gait there: "
      f"{expected_reward(gaits[int(prior.candidates().mean.argmax())]):.3f}")
