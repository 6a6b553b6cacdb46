"""Temporally correlated exploration: the policy's Gaussian sampled with colored noise.

SAC samples each training action independently: ``tanh(loc + scale · ε)`` with white ε. Over a
40-step episode white noise averages out, so the arm jitters around the mean action; pushing a
box into the wall and tipping it needs the same push for many steps. Colored noise (Eberhard et
al., "Pink Noise Is All You Need", ICLR 2023) draws ε for a whole episode at once with a power
spectrum 1/f^β: β = 0 is white, β = 1 pink, β = 2 red (a random walk's). Each step still sees
ε ~ N(0, 1), so the policy's scale means what it did; only the correlation over time changes.
The losses never see ε (off-policy), so nothing else changes. The noise comes from the
``colorednoise`` package, whose generator the paper's own code uses.
"""

from __future__ import annotations

import colorednoise
import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import ProbabilisticActor
from torchrl.modules.distributions.utils import safetanh_noeps


class ColoredNoisePolicy(TensorDictModuleBase):
    """``actor`` with colored sampling noise in ``ExplorationType.RANDOM``; otherwise ``actor``.

    Call ``new_episodes(seed)`` before each batch of episodes: it draws every env's noise for
    ``episode_steps`` steps, and the policy's calls then take one step of it each.
    """

    def __init__(
        self, actor: ProbabilisticActor, beta: float, num_envs: int, action_dim: int, episode_steps: int
    ) -> None:
        super().__init__()
        if not beta > 0:
            raise ValueError(f"beta={beta} must be > 0 (0 is the actor's own white sampling)")
        self.actor = actor
        self.beta = float(beta)
        self.shape = (num_envs, action_dim, episode_steps)
        self.in_keys = list(actor.in_keys)
        self.out_keys = ["loc", "scale", "action"]
        self._noise: torch.Tensor | None = None
        self._step = 0

    def new_episodes(self, seed: int) -> None:
        """Draw the noise of the next episode of every env (repeatable: ``seed`` decides it)."""
        noise = colorednoise.powerlaw_psd_gaussian(
            self.beta, self.shape, random_state=np.random.default_rng(seed)
        )
        # (envs, steps, action): one row per step.
        self._noise = torch.as_tensor(np.swapaxes(noise, 1, 2).copy(), dtype=torch.float32)
        self._step = 0

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if exploration_type() != ExplorationType.RANDOM:
            result: TensorDictBase = self.actor(tensordict)
            return result
        if self._noise is None:
            raise RuntimeError("call new_episodes(seed) before collecting with colored noise")
        if self._step >= self._noise.shape[1]:
            raise RuntimeError(
                f"colored noise drawn for {self._noise.shape[1]} steps, asked for step {self._step + 1}: "
                "call new_episodes(seed) at the start of each batch of episodes"
            )
        params = self.actor.get_dist_params(tensordict)  # loc and scale, as the distribution gets them
        loc, scale = params["loc"], params["scale"]
        noise = self._noise[:, self._step].to(loc.device).reshape(loc.shape)
        self._step += 1
        # TanhNormal's own squashing (clamped one float resolution inside ±1).
        tensordict.set("action", safetanh_noeps(loc + scale * noise))
        return tensordict
