"""A batched ``ScaraRRP-v0``: N arms stepped by one set of numpy array operations.

    envs = gym.make_vec("ScaraRRP-v0", num_envs=1024, vectorization_mode="vector_entry_point",
                        scenario="paper-disturbed")

Same options, scenarios, spaces, reward, termination and truncation as the single env
(:mod:`sarf_gym.envs.scara_rrp`), and the same physics: both run the one transcription of the RK4 step in
:func:`sarf_gym.integrator.make_scalar_stepper`, here on arrays of shape ``(N,)``. Gymnasium's
autoreset semantics (``autoreset_mode`` "next_step", the default, or "same_step"); per-env seeding as
``SyncVectorEnv`` (env i gets ``seed + i``), so that env i equals a single env seeded ``seed + i``.

Info holds arrays with one row per env, with Gymnasium's ``_key`` masks: ``t``, ``q``, ``qd``, ``q_des``,
``qd_des``, ``qdd_des``, ``tracking_error``, ``torque``, ``saturated``, ``diverged``. The privileged
terms are not batched: use :class:`sarf_gym.plant.ScaraPlant`'s methods, which broadcast, on ``info["q"]``.

Random draws (``start="random"``, ``start_noise``, observation noise) come from each env's own
generator so that they equal the single env's; they loop over envs, the physics never does.
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sarf_gym.envs.scara_rrp import RESET_OPTIONS, ScaraRRPEnv, initial_state
from sarf_gym.integrator import make_scalar_stepper
from sarf_gym.scenarios import START_MODES, make_config
from sarf_gym.trajectories import make_reference

__all__ = ["ScaraRRPVectorEnv"]

_INFO_KEYS = ("t", "q", "qd", "q_des", "qd_des", "qdd_des", "tracking_error", "torque", "saturated", "diverged")


class ScaraRRPVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, scenario: str | None = None, max_episode_steps: int | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP, render_mode: str | None = None,
                 **options):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("the batched ScaraRRP-v0 does not render; use the single env with render_mode")
        modes = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
                 AutoresetMode.NEXT_STEP: AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP: AutoresetMode.SAME_STEP}
        mode = modes.get(autoreset_mode)
        if mode is None:
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got {autoreset_mode!r}")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.num_envs = int(num_envs)
        self.config = make_config(scenario, **options)
        self.scenario = scenario
        cfg = self.config
        # one single env for its spaces and plants: the batched env must expose exactly the same
        template = ScaraRRPEnv(scenario=scenario, **options)
        self.single_action_space = template.action_space
        self.single_observation_space = template.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.plant = template.plant
        self.nominal_plant = template.nominal_plant
        self.reference = make_reference(cfg.reference)
        self._obs_low, self._obs_high = template._obs_low, template._obs_high
        self.dt = cfg.dt
        limit = cfg.max_episode_steps
        self.max_episode_steps = limit if max_episode_steps is None else min(limit, int(max_episode_steps))
        self._step_fn = make_scalar_stepper(self.plant, cfg.dt, cfg.substeps, vectorised=True)
        self._limit = np.asarray(cfg.torque_limit)
        w = cfg.reward_weights
        self._w = (w["position"], w["velocity"], w["torque"])
        self._noisy = cfg.position_noise > 0 or cfg.velocity_noise > 0
        n = self.num_envs
        self._q = np.zeros((n, 3))
        self._qd = np.zeros((n, 3))
        self._k = np.zeros(n, dtype=np.int64)
        self._rngs = [None] * n
        self._needs_reset = np.zeros(n, dtype=bool)
        self._started = False

    # --- seeding and resets --------------------------------------------------------------------------
    def _seed(self, seed):
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"reset seed must be an int or {n} seeds, got {len(seeds)}")
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)

    def _initial_state(self, i: int, options: dict):
        return initial_state(self.reference, options.get("start", self.config.start),
                             options.get("start_noise", self.config.start_noise), self._rngs[i])

    def reset(self, *, seed=None, options: dict | None = None):
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS) - {"reset_mask"})
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; allowed: {list(RESET_OPTIONS) + ['reset_mask']}")
        if options.get("start", self.config.start) not in START_MODES:
            raise ValueError(f"reset option start must be one of {list(START_MODES)}, got {options['start']!r}")
        mask = np.asarray(options.pop("reset_mask", np.ones(self.num_envs, bool)), dtype=bool)
        if mask.shape != (self.num_envs,):
            raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        self._seed(seed)
        for i in np.flatnonzero(mask):
            q0, qd0 = self._initial_state(i, options)
            self._q[i], self._qd[i] = q0, qd0
        for key in ("q0", "qd0"):
            if key in options:
                value = np.broadcast_to(np.asarray(options[key], dtype=float), (self.num_envs, 3))
                if not np.all(np.isfinite(value)):
                    raise ValueError(f"reset option {key} must be finite numbers of shape (3,) or (N, 3)")
                (self._q if key == "q0" else self._qd)[mask] = value[mask]
        self._k[mask] = 0
        self._needs_reset[mask] = False
        self._started = True
        obs, info = self._observe(np.zeros((self.num_envs, 3)), np.zeros(self.num_envs, bool), np.zeros(self.num_envs, bool))
        return obs, info

    # --- stepping --------------------------------------------------------------------------------------
    def step(self, actions):
        if not self._started:
            raise RuntimeError("ScaraRRP-v0 (batched): call reset() before step()")
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, 3):
            raise ValueError(f"actions must have shape ({self.num_envs}, 3), got {actions.shape}")
        a = actions.astype(np.float64)
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"action of env {i} must be finite, got {actions[i]!r}")
        resetting = self._needs_reset.copy() if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP else None
        np.clip(a, -1.0, 1.0, out=a)
        torque = a * self._limit
        q, qd = self._q, self._qd
        t0 = self._times()
        new = self._step_fn(q[:, 0], q[:, 1], q[:, 2], qd[:, 0], qd[:, 1], qd[:, 2],
                            torque[:, 0], torque[:, 1], torque[:, 2], t0)
        new_q = np.stack(new[:3], axis=1)
        new_qd = np.stack(new[3:], axis=1)
        ql, vl = self.config.position_limit, self.config.velocity_limit
        inside = (np.abs(new_q) <= ql).all(axis=1) & (np.abs(new_qd) <= vl).all(axis=1)  # NaN fails
        if not inside.all():
            finite = np.isfinite(new_q).all(axis=1) & np.isfinite(new_qd).all(axis=1)
            keep = ~finite[:, None]
            new_q = np.clip(np.where(keep, q, new_q), -ql, ql)
            new_qd = np.clip(np.where(keep, qd, new_qd), -vl, vl)
        self._q, self._qd = new_q, new_qd
        self._k += 1
        saturated = (np.abs(a) == 1.0).any(axis=1)
        terminated = ~inside
        truncated = (self._k >= self.max_episode_steps) & ~terminated

        if resetting is not None and resetting.any():  # next-step autoreset: these envs only reset
            for i in np.flatnonzero(resetting):
                self._q[i], self._qd[i] = self._initial_state(i, {})
            self._k[resetting] = 0
            terminated[resetting] = False
            truncated[resetting] = False
            torque[resetting] = 0.0
            saturated[resetting] = False
        obs, info = self._observe(torque, saturated, terminated)
        ref_q, ref_qd = info["q_des"], info["qd_des"]
        e = self._q - ref_q
        f = self._qd - ref_qd
        w_pos, w_vel, w_tau = self._w
        cost = (
            w_pos * (e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2])
            + w_vel * (f[:, 0] * f[:, 0] + f[:, 1] * f[:, 1] + f[:, 2] * f[:, 2])
            + w_tau * (a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1] + a[:, 2] * a[:, 2])
        )
        if terminated.any():
            cost = np.where(terminated, cost * (1 + np.maximum(self.max_episode_steps - self._k, 0)), cost)
        reward = -cost
        if resetting is not None:
            reward[resetting] = 0.0
        done = terminated | truncated
        if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP:
            self._needs_reset = done
        elif done.any():  # same-step autoreset: report the final obs and info, return the reset obs
            info["final_obs"] = np.where(done[:, None], obs, np.nan).astype(np.float32)
            info["_final_obs"] = done.copy()
            for i in np.flatnonzero(done):
                self._q[i], self._qd[i] = self._initial_state(i, {})
            self._k[done] = 0
            obs[done] = self._observe(np.zeros((self.num_envs, 3)), np.zeros(self.num_envs, bool),
                                      np.zeros(self.num_envs, bool))[0][done]
        return obs, reward, terminated, truncated, info

    def _times(self):
        """Each env's time; a Python float when all envs share it (the usual case: episodes of one length
        started together), so that the time-dependent terms are computed once instead of N times."""
        k = self._k
        if k[0] == k[-1] and (k == k[0]).all():
            return int(k[0]) * self.dt
        return k * self.dt

    def _observe(self, torque, saturated, diverged):
        t = self._times()
        if isinstance(t, float):
            ref = np.array(self.reference.at(t))
            q_des, qd_des, qdd_des = (np.broadcast_to(ref[i:i + 3], (self.num_envs, 3)).copy() for i in (0, 3, 6))
            t = np.full(self.num_envs, t)
        else:
            q_des, qd_des, qdd_des = self.reference.evaluate(t)
        obs64 = np.concatenate([self._q, self._qd, q_des, qd_des, qdd_des], axis=1)
        if self._noisy:
            cfg = self.config
            for i in range(self.num_envs):  # each env's own generator, as the single env
                obs64[i, 0:3] += self._rngs[i].normal(0.0, cfg.position_noise, 3)
                obs64[i, 3:6] += self._rngs[i].normal(0.0, cfg.velocity_noise, 3)
            np.clip(obs64, self._obs_low, self._obs_high, out=obs64)
        values = {
            "t": t, "q": self._q.copy(), "qd": self._qd.copy(), "q_des": q_des, "qd_des": qd_des,
            "qdd_des": qdd_des, "tracking_error": self._q - q_des, "torque": torque,
            "saturated": saturated, "diverged": diverged,
        }
        info = {}
        everyone = np.ones(self.num_envs, dtype=bool)
        for key in _INFO_KEYS:
            info[key] = values[key]
            info["_" + key] = everyone
        return obs64.astype(np.float32), info
