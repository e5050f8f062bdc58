"""A policy-smoothness phase for PPO (CAPS's temporal and spatial terms), run after each of SB3's updates.

CAPS (Mysore et al., "Regularizing Action Policies for Smooth Control with Reinforcement Learning", ICRA
2021) adds two terms to the policy loss: a *temporal* one, ``||mu(s_t) - mu(s_t+1)||``, that makes
consecutive actions alike, and a *spatial* one, ``||mu(s) - mu(s~)||`` with ``s~ ~ N(s, sigma^2)``, that
makes nearby states act alike. They act on the policy's mean directly, by gradient, not through the reward's
noisy returns as a cost on the action's change does.

Here they run as a phase of their own after SB3's PPO update, on that rollout's observations, so SB3's
loss stays SB3's: a few minibatch steps on

    ||mu(s) - mu_0(s)||^2 + temporal ||mu(s_t) - mu(s_t+1)||^2 + spatial ||mu(s) - mu(s~)||^2
                          + curvature ||mu(s_t) - 2 mu(s_t+1) + mu(s_t+2)||^2

(mean over the batch and the 3 action entries), where ``mu_0`` is the mean action PPO's update ended with
(fixed during the phase): the anchor keeps the phase a projection of PPO's policy onto smoother ones, not a
drift towards a constant. The *curvature* term is ours, not CAPS's: the second difference of the mean
over three consecutive decisions. A period-2 zigzag of amplitude A costs it 16 A^2 against the temporal
term's 4 A^2, while a torque that follows a smooth reference (a sine at frequency f, decisions dt apart)
costs it about (2 pi f dt)^2 times the temporal term's: it prices chatter without pricing the change that
tracking needs. Only the parameters the mean action depends on get gradients: the actor's (and a
features extractor the value net shares, if it has parameters; MlpPolicy's has none), not the value net's. Pairs
``(s_t, s_t+1)`` and triples ``(s_t, s_t+1, s_t+2)`` come from the same env in the same episode (the rollout's
``episode_starts``). With the curvature term the phase walks triples, and the anchor and temporal terms take
their first two steps: each run's last pair is left out of them. Everything
the phase reads is the policy's own experience: no information another agent lacks.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO

from sarf_gym._utils.validation import integer, non_negative, positive
from sarf_gym.rl.sb3_agent import mean_action_forward

__all__ = ["PolicySmoothness", "SmoothPPO", "consecutive_steps", "smoothness_loss", "temporal_pairs"]


@dataclasses.dataclass(frozen=True)
class PolicySmoothness:
    """The phase's weights (``policy_smoothness`` in a PPO YAML): ``temporal``, ``spatial`` and ``curvature``
    (>= 0, not all 0), ``sigma`` the spatial perturbation's standard deviation in the policy's (normalised)
    observation units, ``epochs`` passes over the rollout, in minibatches of PPO's ``batch_size``. ``temporal``
    is 1 unless given: a curvature-only phase says ``temporal: 0``."""

    temporal: float = 1.0
    spatial: float = 0.0
    sigma: float = 0.05
    epochs: int = 1
    curvature: float = 0.0

    def __post_init__(self):
        non_negative("policy_smoothness.temporal", self.temporal)
        non_negative("policy_smoothness.spatial", self.spatial)
        non_negative("policy_smoothness.curvature", self.curvature)
        if self.temporal == 0 and self.spatial == 0 and self.curvature == 0:
            raise ValueError("policy_smoothness needs temporal, spatial or curvature > 0 (all are 0: drop the key)")
        positive("policy_smoothness.sigma", self.sigma)
        integer("policy_smoothness.epochs", self.epochs, minimum=1)

    @classmethod
    def from_config(cls, config) -> "PolicySmoothness":
        """From the YAML's mapping; an unknown key is named with the allowed ones."""
        if isinstance(config, cls):
            return config
        if not isinstance(config, dict):
            raise ValueError(
                f"policy_smoothness must be a mapping of {[f.name for f in dataclasses.fields(cls)]}, got {config!r}"
            )
        allowed = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(config) - set(allowed))
        if unknown:
            raise ValueError(f"policy_smoothness: unknown key(s) {unknown}; allowed: {allowed}")
        return cls(**config)


def consecutive_steps(episode_starts: np.ndarray, length: int) -> tuple[np.ndarray, ...]:
    """``length`` index arrays into a rollout flattened as SB3 flattens it after its update (env-major: index
    ``env * n_steps + step``), the k-th holding the k-th observation of every run of ``length`` consecutive
    observations of one env within one episode; ``episode_starts`` has shape ``(n_steps, n_envs)`` (1 where
    an episode began at that step)."""
    n_steps, n_envs = episode_starts.shape
    runs = n_steps - length + 1
    first = np.arange(n_envs)[:, None] * n_steps + np.arange(runs)[None, :]
    same_episode = np.ones((n_envs, runs), dtype=bool)
    for offset in range(1, length):
        same_episode &= episode_starts[offset : offset + runs, :].T == 0
    first = first[same_episode]
    return tuple(first + offset for offset in range(length))


def temporal_pairs(episode_starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`consecutive_steps` of length 2: every pair of consecutive observations of one env in one episode."""
    return consecutive_steps(episode_starts, 2)


def smoothness_loss(
    mean_action,
    observations,
    anchor,
    next_observations,
    settings: PolicySmoothness,
    generator: th.Generator | None = None,
    after_next_observations=None,
) -> th.Tensor:
    """The phase's loss on one minibatch: ``mean_action`` maps observations to the policy's mean action,
    ``anchor`` is ``mu_0(observations)``; the temporal term is left out when ``next_observations`` is None,
    the curvature term when ``after_next_observations`` (the observations after those) is."""
    mu = mean_action(observations)
    loss = ((mu - anchor) ** 2).mean()
    curvature = settings.curvature > 0 and after_next_observations is not None
    mu_next = None
    if next_observations is not None and (settings.temporal > 0 or curvature):
        mu_next = mean_action(next_observations)
    if settings.temporal > 0 and mu_next is not None:
        loss = loss + settings.temporal * ((mu - mu_next) ** 2).mean()
    if curvature and mu_next is not None:
        second_difference = mu - 2.0 * mu_next + mean_action(after_next_observations)
        loss = loss + settings.curvature * (second_difference**2).mean()
    if settings.spatial > 0:
        noise = th.randn(observations.shape, generator=generator, dtype=observations.dtype) * settings.sigma
        loss = loss + settings.spatial * ((mu - mean_action(observations + noise)) ** 2).mean()
    return loss


class SmoothPPO(PPO):
    """SB3's PPO followed, after each update, by the smoothness phase of this module. ``policy_smoothness``
    is a :class:`PolicySmoothness` or its mapping (default: its defaults, the temporal term alone at 1).
    Saved and loaded as a PPO model (``PPO.load`` reads it; the phase only matters while training)."""

    def __init__(self, *args, policy_smoothness=None, **kwargs):
        self.policy_smoothness = PolicySmoothness.from_config(policy_smoothness or {})
        super().__init__(*args, **kwargs)
        if not isinstance(self.observation_space, spaces.Box):
            raise ValueError(
                f"SmoothPPO takes a Box observation space (its phase perturbs and pairs flat "
                f"observations), got {self.observation_space}"
            )

    def _excluded_save_params(self) -> list[str]:
        # the zip stays a plain PPO zip: nothing of ours is pickled into it
        return [*super()._excluded_save_params(), "policy_smoothness"]

    def _mean_action(self, observations: th.Tensor) -> th.Tensor:
        return mean_action_forward(self.policy)(observations)  # the evaluation's path to the mean, with gradients

    def train(self) -> None:
        super().train()
        self._smoothness_phase()

    def _smoothness_phase(self) -> None:
        settings = self.policy_smoothness
        buffer = self.rollout_buffer
        if not buffer.generator_ready:  # consecutive_steps indexes the buffer as SB3's update leaves it, flattened
            raise RuntimeError("the smoothness phase runs after PPO's update, on the rollout it flattened")
        observations = th.as_tensor(buffer.observations.reshape(len(buffer.observations), -1), device=self.device)
        # with the curvature term the phase walks triples (their first two steps are the temporal pairs)
        runs = consecutive_steps(buffer.episode_starts, 3 if settings.curvature > 0 else 2)
        with th.no_grad():
            anchor = self._mean_action(observations)
        optimizer = self.policy.optimizer
        losses = []
        for _ in range(settings.epochs):
            order = np.random.permutation(len(runs[0]))  # SB3 seeds numpy's global generator with the run's seed
            for start in range(0, len(order), self.batch_size):
                batch = [th.as_tensor(steps[order[start : start + self.batch_size]]) for steps in runs]
                i, j = batch[0], batch[1]
                after_next = observations[batch[2]] if len(batch) == 3 else None
                loss = smoothness_loss(
                    self._mean_action, observations[i], anchor[i], observations[j], settings, after_next_observations=after_next
                )
                optimizer.zero_grad(set_to_none=True)  # so what the mean does not depend on gets no step at all
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                optimizer.step()
                losses.append(loss.item())
        self.logger.record("train/smoothness_loss", float(np.mean(losses)) if losses else 0.0)
