"""A batched ``ScaraRRP-v0``: N arms stepped together, with no Python loop over envs.

    envs = gym.make_vec("ScaraRRP-v0", num_envs=1024, vectorization_mode="vector_entry_point",
                        scenario="paper-disturbed")

The spec is the docstring of :class:`ScaraRRPVectorEnv` (what differs from or batches the single env's,
:class:`~sarf_gym.envs.scara_rrp.ScaraRRPEnv`). Random draws (``start="random"``, ``start_noise``,
observation noise) come from each env's own generator so that they equal the single env's. Start states
loop over the envs that reset; observation noise is drawn in blocks of
:data:`~sarf_gym.envs.scara_rrp.NOISE_BLOCK` observations per env (as the single env draws it), so that a
step adds it to every env at once and the loop over envs runs once per block. The physics never loops in
Python.
"""

from __future__ import annotations

import copy

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sarf_gym._utils.validation import integer
from sarf_gym.envs.scara_rrp import (
    NOISE_BLOCK,
    ScaraRRPEnv,
    check_reset_options,
    check_seed,
    draw_episode,
    initial_state,
    noise_block,
    options_dict,
    real_array,
)
from sarf_gym.envs.signature import with_option_signature
from sarf_gym.physics.backends import resolve_backend
from sarf_gym.physics.integrator import advance_arms, advance_arms_compiled, constants_rows, saturate_arrays
from sarf_gym.tasks.cost import inertia_constants, observe, observe_compiled
from sarf_gym.tasks.features import disturbance_estimate, error_integral_step, integral_decay, tracking_features
from sarf_gym.tasks.references import SineFamily, sine_rows
from sarf_gym.tasks.scenarios import REWARD_TERMS, make_config

__all__ = ["ScaraRRPVectorEnv", "observe", "observe_compiled"]

_INFO_KEYS = ("t", "q", "qd", "q_des", "qd_des", "qdd_des", "tracking_error", "torque", "saturated", "diverged")


def _select_backend(backend):
    """``(name, advance, observe)`` of the backend :func:`~sarf_gym.physics.backends.resolve_backend` picks."""
    if resolve_backend(backend) == "numpy":
        return "numpy", advance_arms, observe
    return "numba", advance_arms_compiled(), observe_compiled()


_AUTORESET_MODES = {
    "next_step": AutoresetMode.NEXT_STEP,
    "same_step": AutoresetMode.SAME_STEP,
    AutoresetMode.NEXT_STEP: AutoresetMode.NEXT_STEP,
    AutoresetMode.SAME_STEP: AutoresetMode.SAME_STEP,
}


def _autoreset_mode(autoreset_mode) -> AutoresetMode:
    mode = _AUTORESET_MODES.get(autoreset_mode)
    if mode is None:
        raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got {autoreset_mode!r}")
    return mode


def _final_info(info: dict, done: np.ndarray) -> dict:
    """The info of the envs that ended (``done``) as SyncVectorEnv's ``final_info``: the entries, masks ``done``."""
    final_info = {}
    for key in _INFO_KEYS:
        final_info[key] = info[key]
        final_info["_" + key] = done.copy()
    final_info["reward_terms"] = {key: info["reward_terms"][key] for key in REWARD_TERMS}
    final_info["reward_terms"].update({"_" + key: done.copy() for key in REWARD_TERMS})
    final_info["_reward_terms"] = done.copy()
    return final_info


@with_option_signature
class ScaraRRPVectorEnv(VectorEnv):
    """``N`` arms of ``ScaraRRP-v0`` stepped together, bit-equal to a ``SyncVectorEnv`` of ``N`` single envs.

    ## Description

    The task, physics and rules of :class:`~sarf_gym.envs.scara_rrp.ScaraRRPEnv` (its docstring is the full
    spec; only what differs or is batched is said here), for ``N`` envs at once with no Python loop over
    envs in the physics. Both run the one scalar transcription of the RK4 step in
    :mod:`sarf_gym.physics.integrator` and the one tracking cost of :mod:`sarf_gym.tasks.cost`. ``self.plant`` and
    ``self.nominal_plant`` are the single env's; ``self.plants`` and ``self.references`` hold each env's
    current arm and reference. ``tests/envs/test_vector_env.py`` compares every observation, reward, flag and
    info entry with a ``SyncVectorEnv`` of single envs, for both backends and both autoreset modes.

    ## Action Space

    ``Box(-1, 1, (N, 3), float32)`` (``batch_space`` of the single env's): one row of normalised torques per
    env, clipped as in the single env. A shape other than ``(N, 3)``, a dtype that is not real numbers, or a
    non-finite entry (naming the env) raises a ValueError before any arm moves. ``actuator_delay`` delays
    each env's torque as in the single env (0 until the first command arrives), with one delay line per env
    that its reset empties (a full reset, ``reset_mask``, either autoreset).

    ## Observation Space

    ``Box((N, 15), float32)`` (``(N, 27)`` or ``(N, 30)`` with the tracking features): one row per env, as
    the single env's, with the same bounds and observation noise drawn from each env's own generator in
    the same blocks of ``NOISE_BLOCK`` observations. ``sensor_delay`` delays each env's measured q and q'
    (not the reference) as in the single env, one delay line per env, filled with its reset's measurement
    at each of its resets.

    ## Rewards

    ``(N,)`` float64, each env's reward as in the single env; ``info["reward_terms"]`` is a dict of ``(N,)``
    arrays with its own ``_key`` masks (as ``SyncVectorEnv`` nests the single env's dict).

    ## Starting State

    ``reset(seed=None, options=None)`` as the single env's, per env: env ``i`` gets ``seed + i`` (or a
    sequence of ``N`` seeds); ``q0``/``qd0`` of shape ``(3,)`` or ``(N, 3)``; ``options["reset_mask"]`` (a bool
    array of shape ``(N,)``) resets only those envs, the others keeping their state, generator and
    observation. Every option and every drawn start is checked before any env changes.

    ## Episode End

    ``terminated`` and ``truncated`` are ``(N,)`` bool arrays, each env's as in the single env. The ended
    envs reset as ``autoreset_mode`` says (Gymnasium's two modes): ``"next_step"`` (the default) resets them
    at the next ``step``, whose actions for them are ignored (reward 0, flags False); ``"same_step"`` resets
    them in the step that ended them, returning their reset observation and info, the final ones under
    ``info["final_obs"]`` (one float32 ``(N, 15)`` array, NaN rows for the envs that did not end, where
    ``SyncVectorEnv`` has an object array) and ``info["final_info"]``.

    ## Info

    Arrays with one row per env and Gymnasium's ``_key`` masks: ``t``, ``q``, ``qd``, ``q_des``, ``qd_des``,
    ``qdd_des``, ``tracking_error``, ``torque``, ``saturated``, ``diverged`` and ``reward_terms``; the
    ``(N, 3)`` entries are views of one fresh buffer per step; ``q``, ``qd`` and ``tracking_error`` are the
    true state, never delayed, and ``torque`` the applied one, as in the single env. There is no
    ``privileged`` entry: use :class:`sarf_gym.physics.plant.ScaraPlant`'s methods, which broadcast, on
    ``info["q"]`` and ``info["qd"]``.

    ## Arguments

    ``gym.make_vec("ScaraRRP-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)``, or
    ``ScaraRRPVectorEnv(num_envs, scenario=None, max_episode_steps=None, autoreset_mode="next_step",
    render_mode=None, backend="auto", **options)``:

    ``num_envs``
        the number of arms N (an integer >= 1).
    ``scenario``
        as the single env's.
    ``max_episode_steps``
        ``None`` (the horizon ends the episode), or a step count that truncates earlier, as ``gym.make``'s
        TimeLimit does on the single env (the divergence penalty still counts the horizon's steps).
    ``autoreset_mode``
        ``"next_step"`` or ``"same_step"`` (or Gymnasium's ``AutoresetMode``), see Episode End.
    ``render_mode``
        ``None`` only: the batched env does not render (render a single env).
    ``backend``
        ``"auto"`` (the default), ``"numba"`` or ``"numpy"``, by the one rule of
        :func:`sarf_gym.physics.backends.resolve_backend`: "numba" runs one compiled loop over arms
        (:func:`sarf_gym.physics.integrator.advance_arms_compiled`, :func:`~sarf_gym.tasks.cost.observe_compiled`; about 3x
        faster than "numpy" at N = 4096); "numpy", the reference, runs the same transcription on arrays of
        shape ``(N,)``. Tests hold the two bit-equal to each other and to N single envs.
    ``options``
        every field of :class:`sarf_gym.tasks.scenarios.ScaraRRPConfig`, per env as in the single env (a reference
        family draws each env's reference per episode, ``mass_randomisation`` each env's arm). Its table
        follows.

    OPTIONS_TABLE

    ## Version History

    * v0: the only version, as the single env's (the same changes within it). Within it, a partial reset
      (``reset_mask``) with ``observe_velocity_change`` and no noise leaves the other envs' observation as it
      was, as ``SyncVectorEnv`` does (it was recomputed with a velocity change of 0).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        backend: str = "auto",
        **options,
    ):
        integer("num_envs", num_envs)
        if render_mode is not None:
            raise ValueError(
                f"the batched ScaraRRP-v0 does not render (render_mode must be None, got {render_mode!r}); "
                "use the single env with render_mode"
            )
        self.metadata = {**self.metadata, "autoreset_mode": _autoreset_mode(autoreset_mode)}
        self.num_envs = int(num_envs)
        self.config = make_config(scenario, **options)
        self.scenario = scenario
        self.backend, self._advance, self._observe_fn = _select_backend(backend)
        # one single env for its spaces and plants: the batched env must expose exactly the same
        template = ScaraRRPEnv(scenario=scenario, backend="numpy", **options)  # never stepped: no kernel to load
        self._copy_single_env(template)
        self._set_time_limits(max_episode_steps)
        cfg = self.config
        self._h = cfg.dt / cfg.substeps
        self._limit = np.asarray(cfg.torque_limit, dtype=np.float64)
        w = cfg.reward_weights
        self._weights = np.array(
            [w["position"], w["velocity"], w["torque"], w["increment"], w["variation"], w["acceleration_variation"]],
            dtype=np.float64,
        )
        self._inertia = np.array(inertia_constants(self.nominal_plant, cfg.torque_limit), dtype=np.float64)
        self._sigma = float(cfg.reward_sigma) if cfg.reward == "log" else 0.0
        self._tolerance = float(cfg.reward_tolerance)
        self._noisy = cfg.position_noise > 0 or cfg.velocity_noise > 0
        self._actuator_delay, self._sensor_delay = cfg.actuator_delay_steps, cfg.sensor_delay_steps
        # an env outside a reset's mask keeps its last observation, which its state alone does not give when
        # it holds noise, delayed measurements or the velocity change of the previous step
        self._keeps_obs = self._noisy or self._sensor_delay > 0 or cfg.observe_velocity_change
        self._decay = integral_decay(cfg.dt, cfg.error_integral_time)
        self._allocate_arms(template.reference)

    def _copy_single_env(self, template: ScaraRRPEnv) -> None:
        self.single_action_space = template.action_space
        self.single_observation_space = template.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.plant = template.plant
        self.nominal_plant = template.nominal_plant
        self._reference_option = template._reference_option
        self._family = isinstance(self._reference_option, SineFamily)
        self._redraws = template._redraws
        self._obs_low, self._obs_high = template._obs_low, template._obs_high
        self._noise_std = template._noise_std
        self.dt = self.config.dt

    def _set_time_limits(self, max_episode_steps) -> None:
        limit = self.config.max_episode_steps
        integer("max_episode_steps", max_episode_steps, allow_none=True)
        # The registration has no max_episode_steps: the horizon ends the episode, as in the single env.
        # A max_episode_steps given to make_vec acts as gym.make's TimeLimit: it truncates at that step
        # even when the step also terminates, and the divergence penalty still counts the horizon's steps,
        # as the single env under a TimeLimit does.
        self._time_limit = None if max_episode_steps is None else int(max_episode_steps)
        self.max_episode_steps = limit if max_episode_steps is None else min(limit, int(max_episode_steps))
        self._penalty_steps = limit

    def _allocate_arms(self, reference) -> None:
        """The per-env state before the first reset, every env on the single env's ``reference``."""
        n, cfg = self.num_envs, self.config
        # each env's current block, row-major by observation so that a step reads one contiguous (N, 6) row
        self._noise = np.zeros((NOISE_BLOCK, n, 6)) if self._noisy else None
        # each env's reference and arm: shared until an episode draws its own (a family, random masses)
        self.references = [reference] * n
        self.plants = [self.plant] * n
        self._constants = constants_rows([self.plant] * (n if cfg.mass_randomisation != (0.0, 0.0) else 1))
        self._sine_width = self._reference_option.max_components if self._family else 0
        self._sine_params = np.zeros((n, 3, 1 + 3 * self._sine_width))
        self._previous = np.zeros((n, 3))
        self._integral = np.zeros((n, 3)) if cfg.observe_error_integral else None
        # observe_velocity_change: each env's last observed q', and whether its episode has not been observed yet
        self._observed_velocity = np.zeros((n, 3), dtype=np.float32)
        self._unobserved = np.ones(n, dtype=bool)
        self._q = np.zeros((n, 3))
        self._qd = np.zeros((n, 3))
        self._k = np.zeros(n, dtype=np.int64)
        self._rngs = [None] * n
        self._needs_reset = np.zeros(n, dtype=bool)
        self._last_obs = None  # kept only when the state does not give it (_keeps_obs)
        # the delay lines, d + 1 rows each (row s % (d + 1) written at the s-th step of the batch, so that a step
        # reads the row written d steps before; a reset fills an env's column): the clipped actions, and the
        # measured q, q' (the observation's float32 entries); None without a delay
        self._tick = 0
        self._commands = np.zeros((self._actuator_delay + 1, n, 3)) if self._actuator_delay else None
        self._measured = np.zeros((self._sensor_delay + 1, n, 6), dtype=np.float32) if self._sensor_delay else None
        self._started = False

    # --- seeding and resets --------------------------------------------------------------------------
    def _seeds(self, seed) -> list:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            check_seed(seed)
            return [int(seed) + i for i in range(n)]
        message = f"reset seed must be None, an int >= 0 or a sequence of {n} ints >= 0 or None, got {seed!r}"
        try:
            seeds = list(seed)
        except TypeError:
            raise ValueError(message) from None
        if len(seeds) != n or not all(
            s is None or (isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s >= 0) for s in seeds
        ):
            raise ValueError(message)
        return seeds

    def _state_option(self, key: str, value) -> np.ndarray:
        n = self.num_envs
        arr = real_array(value)
        if arr is None or arr.shape not in ((3,), (n, 3)) or not np.all(np.isfinite(arr)):
            raise ValueError(f"reset option {key} must be finite numbers of shape (3,) or ({n}, 3), got {value!r}")
        return np.broadcast_to(arr, (n, 3))

    def _reset_mask(self, mask) -> np.ndarray:
        n = self.num_envs
        if mask is None:
            return np.ones(n, dtype=bool)
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,) or not mask.any():
            raise ValueError(f"reset_mask must be a numpy bool array of shape ({n},) with at least one True, got {mask!r}")
        return mask

    def _begin_episode(self, i: int, start=None, noise=None, rng=None):
        """``(reference, plant, q0, qd0)`` of env i's next episode, drawn from its generator (``rng``) as the
        single env draws them; nothing is committed here."""
        cfg = self.config
        rng = self._rngs[i] if rng is None else rng
        reference, plant = self.references[i], self.plants[i]
        if self._redraws:
            reference, plant = draw_episode(cfg, self._reference_option, self.plant, self.nominal_plant, rng)
        q0, qd0 = initial_state(
            reference,
            cfg.start if start is None else start,
            cfg.start_noise if noise is None else noise,
            rng,
            cfg.reference_start_share,
        )
        return reference, plant, q0, qd0

    def _commit_episode(self, i: int, reference, plant) -> None:
        if self._family:
            self._sine_params[i] = reference.padded(self._sine_width)
        if self._constants.shape[0] > 1:
            self._constants[i] = constants_rows([plant])[0]
        self.references[i], self.plants[i] = reference, plant

    def _autoreset(self, rows) -> None:
        for i in rows:
            reference, plant, self._q[i], self._qd[i] = self._begin_episode(i)
            self._commit_episode(i, reference, plant)
        self._k[rows] = 0
        self._previous[rows] = 0.0
        if self._commands is not None:
            self._commands[:, rows] = 0.0
        if self._integral is not None:
            self._integral[rows] = 0.0
        self._unobserved[rows] = True

    def reset(self, *, seed=None, options: dict | None = None):
        """Reset every env, or those of ``options["reset_mask"]`` (a bool array, as ``SyncVectorEnv``).

        ``seed`` and the options are those of the single env, per env (``q0``/``qd0`` of shape ``(3,)`` or
        ``(N, 3)``). Everything is checked before any env changes. Envs outside the mask keep their state,
        generator and observation; the info's ``_key`` masks are the reset mask.
        """
        options = options_dict(options)
        mask = self._reset_mask(options.pop("reset_mask", None))
        start, noise = check_reset_options(options, self.config, extra=("reset_mask",), reference=self._reference_option)
        seeds = self._seeds(seed)
        overrides = {key: self._state_option(key, options[key]) for key in ("q0", "qd0") if key in options}
        rows = np.flatnonzero(mask)
        rngs = list(self._rngs)
        draws = self._redraws or start in ("random", "mixed") or noise > 0
        for i in rows:
            if seeds[i] is not None or rngs[i] is None:
                rngs[i], _ = seeding.np_random(seeds[i])
            elif draws:  # draw from a copy, so that a reset that fails below leaves every generator as it was
                rngs[i] = copy.deepcopy(rngs[i])
        q, qd = self._q.copy(), self._qd.copy()
        # new generators, episodes and states are committed only once every check has passed
        episodes = {}
        for i in rows:
            reference, plant, q[i], qd[i] = self._begin_episode(i, start, noise, rngs[i])
            episodes[i] = (reference, plant)
        if "q0" in overrides:
            q[mask] = overrides["q0"][mask]
        if "qd0" in overrides:
            qd[mask] = overrides["qd0"][mask]
        ql, vl = self.config.position_limit, self.config.velocity_limit
        outside = (np.abs(q[rows]) > ql).any(axis=1) | (np.abs(qd[rows]) > vl).any(axis=1)
        if outside.any():
            i = int(rows[np.flatnonzero(outside)[0]])
            raise ValueError(
                f"initial state of env {i} q0={q[i].tolist()}, qd0={qd[i].tolist()} lies outside "
                f"|q| <= position_limit={ql}, |q'| <= velocity_limit={vl}"
            )
        self._rngs = rngs
        for i, (reference, plant) in episodes.items():
            self._commit_episode(i, reference, plant)
        self._q, self._qd = q, qd
        self._k[mask] = 0
        self._previous[mask] = 0.0
        if self._commands is not None:
            self._commands[:, mask] = 0.0
        if self._integral is not None:
            self._integral[mask] = 0.0
        self._unobserved[mask] = True
        self._needs_reset[mask] = False
        self._started = True
        previous = self._last_obs
        obs, info, _ = self._observe_at_rest(rows)
        if previous is not None and not mask.all():  # the other envs keep their (noisy, delayed) observation
            obs[~mask] = previous[~mask]
        if self._keeps_obs:
            self._last_obs = obs.copy()
        return obs, info

    # --- stepping --------------------------------------------------------------------------------------
    def step(self, actions):
        if not self._started:
            raise RuntimeError("ScaraRRP-v0 (batched): call reset() before step()")
        a = self._checked_actions(actions)
        next_step = self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        # next-step autoreset: the envs that ended last step only reset, their actions ignored (as SyncVectorEnv)
        resetting = self._needs_reset if next_step and self._needs_reset.any() else None
        if resetting is not None:
            a = a.copy()
            a[resetting] = 0.0
        clipped, torque, saturated, inside = self._advance_arms(a, actions)
        previous, self._previous = self._previous, clipped
        self._k += 1
        self._tick += 1
        terminated = ~inside
        truncated = (self._k >= self._penalty_steps) & inside
        if self._time_limit is not None:
            truncated |= self._k >= self._time_limit
        if resetting is not None:
            self._previous = clipped.copy()
            self._autoreset(np.flatnonzero(resetting))
            for flags, value in ((terminated, False), (truncated, False), (inside, True), (torque, 0.0), (saturated, False)):
                flags[resetting] = value
        obs, info, reward = self._observe(torque, clipped, previous, inside, saturated, terminated.copy())
        if resetting is not None:
            reward[resetting] = 0.0
            for key in REWARD_TERMS:
                info["reward_terms"][key][resetting] = 0.0
        done = terminated | truncated
        if next_step:
            self._needs_reset = done
        elif done.any():
            self._autoreset_same_step(done, clipped, obs, info)
        return obs, reward, terminated, truncated, info

    def _checked_actions(self, actions) -> np.ndarray:
        """``actions`` as a contiguous float64 ``(N, 3)`` array, or a ValueError naming what is wrong."""
        actions = np.asarray(actions)
        n = self.num_envs
        if actions.shape != (n, 3):
            raise ValueError(f"actions must have shape ({n}, 3), got {actions.shape}")
        if actions.dtype.kind not in "fiub":
            raise ValueError(f"actions must be real numbers, got dtype {actions.dtype}")
        return np.ascontiguousarray(actions, dtype=np.float64)

    def _advance_arms(self, a: np.ndarray, actions):
        """Advance every arm one control period (the backend's kernel): ``(clipped, torque, saturated, inside)``.
        A non-finite action is refused (naming the env and its ``actions`` row) before any arm moves. With
        ``actuator_delay`` the clipped actions enter the delay line and the arms get those of d steps before
        (``torque`` and ``saturated`` are theirs); ``clipped`` is this step's, the reward's and the next
        previous action."""
        n, cfg = self.num_envs, self.config
        command = None
        if self._commands is not None:
            finite = np.isfinite(a).all(axis=1)
            if not finite.all():
                bad = int(np.flatnonzero(~finite)[0])
                raise ValueError(f"action of env {bad} must be finite, got {np.asarray(actions)[bad]!r}")
            command = np.empty((n, 3))
            command[:, 0], command[:, 1], command[:, 2] = saturate_arrays(a[:, 0], a[:, 1], a[:, 2])
            line, s = self._commands, self._tick + 1  # this is the batch's step s
            line[s % line.shape[0]] = command
            a = line[(s + 1) % line.shape[0]]  # written at step s - d (or zeros, d steps after a reset)
        clipped = np.empty((n, 3))  # a fresh array: it becomes the previous action
        torque = np.empty((n, 3))
        saturated = np.empty(n, dtype=bool)
        inside = np.empty(n, dtype=bool)
        bad = self._advance(
            self._constants,
            self._h,
            cfg.substeps,
            self.dt,
            self._k,
            a,
            self._limit,
            cfg.position_limit,
            cfg.velocity_limit,
            self._q,
            self._qd,
            clipped,
            torque,
            saturated,
            inside,
        )
        if bad >= 0:
            raise ValueError(f"action of env {bad} must be finite, got {np.asarray(actions)[bad]!r}")
        return (clipped if command is None else command), torque, saturated, inside

    def _autoreset_same_step(self, done, clipped, obs, info) -> None:
        """Same-step autoreset, as SyncVectorEnv: the envs that ended reset now; ``obs`` and ``info`` (changed in
        place) get their reset observation and info, the final ones under ``final_obs`` and ``final_info``."""
        rows = np.flatnonzero(done)
        info["final_obs"] = np.where(done[:, None], obs, np.nan).astype(np.float32)
        info["_final_obs"] = done.copy()
        info["final_info"] = _final_info(info, done)
        info["_final_info"] = done.copy()
        self._previous = clipped.copy()
        self._autoreset(rows)
        reset_obs, reset_info, _ = self._observe_at_rest(rows)
        obs[done] = reset_obs[done]
        for key in _INFO_KEYS:
            pick = done[:, None] if reset_info[key].ndim == 2 else done
            info[key] = np.where(pick, reset_info[key], info[key])
        info["reward_terms"] = {
            key: np.where(done, 0.0, info["reward_terms"][key]) if not key.startswith("_") else info["reward_terms"][key]
            for key in info["reward_terms"]
        }
        if self._keeps_obs:
            self._last_obs = obs.copy()

    def _reference_rows(self):
        """The reference of every env as ``(1, 9)`` when all envs share the reference and the time (the
        usual case without a family: episodes of one length started together, computed once), else
        ``(N, 9)``."""
        k = self._k
        if self._family:
            return sine_rows(self._sine_params, k * self.dt)
        reference = self.references[0]
        if k[0] == k[-1] and (k == k[0]).all():
            return np.array([reference.at(int(k[0]) * self.dt)])
        return np.concatenate(reference.evaluate(k * self.dt), axis=1)

    def _observe_at_rest(self, rows=None):
        n = self.num_envs
        zeros = np.zeros((n, 3))
        return self._observe(zeros, zeros, zeros, np.ones(n, bool), np.zeros(n, bool), np.zeros(n, bool), rows)

    def _add_noise(self, buf, obs, rows) -> None:
        """The noisy observation of ``rows`` (all by default): each env's own block of standard normals,
        refilled from its generator at the block's first observation, as the single env."""
        row = self._k % NOISE_BLOCK
        for i in np.flatnonzero(row == 0) if rows is None else [i for i in rows if row[i] == 0]:
            self._noise[:, i] = noise_block(self._rngs[i])
        # envs stepped together share the row (a contiguous (N, 6) view, no gather). Only q and q' take
        # noise: the reference columns lie inside their bounds, where the single env's clip keeps them
        z = self._noise[row[0]] if row[0] == row[-1] and (row == row[0]).all() else self._noise[row, np.arange(self.num_envs)]
        noisy = buf[:, 0:6] + self._noise_std * z
        np.minimum(np.maximum(noisy, self._obs_low[:6], out=noisy), self._obs_high[:6], out=noisy)  # the clip
        if rows is None:
            obs[:, 0:6] = noisy
        else:
            obs[rows, 0:6] = noisy[rows]

    def _delay_measurements(self, obs, rows) -> None:
        """Put the measurements of this step (``obs[:, 0:6]``) into the sensor's delay line and those of
        ``sensor_delay`` steps ago in their place, as the single env; the envs just reset (``rows``, or those
        at k = 0 in a step: next-step autoreset) fill their column with their own."""
        line, measured = self._measured, obs[:, 0:6]
        if rows is not None:
            line[:, rows] = measured[rows]
            return
        s = self._tick
        line[s % line.shape[0]] = measured
        fresh = np.flatnonzero(self._k == 0)
        if fresh.size:
            line[:, fresh] = measured[fresh]
        measured[:] = line[(s + 1) % line.shape[0]]

    def _featured(self, obs, rows):
        """The tracking features of ``obs``; the error integral and the last observed velocity advance for
        ``rows`` only (all by default)."""
        cfg = self.config
        if self._integral is not None:
            advanced = error_integral_step(self._integral, obs, self._decay, cfg.feature_scales[0])
            if rows is None:
                self._integral = advanced
            else:
                self._integral[rows] = advanced[rows]
        previous_velocity = None
        if cfg.observe_velocity_change:
            velocity = obs[:, 3:6]
            previous_velocity = np.where(self._unobserved[:, None], velocity, self._observed_velocity)
            sel = slice(None) if rows is None else rows
            self._observed_velocity[sel] = velocity[sel]
            self._unobserved[sel] = False
        disturbance = None
        if cfg.observe_disturbance_estimate:
            disturbance = disturbance_estimate(self.nominal_plant, obs, previous_velocity, self._previous, self._limit, self.dt)
        return tracking_features(
            obs,
            self._previous if cfg.observe_previous_action else None,
            cfg.feature_scales,
            self._integral,
            cfg.invariant_positions,
            cfg.scheduled_errors,
            previous_velocity,
            disturbance,
        )

    def _observe(self, torque, clipped, previous, inside, saturated, diverged, rows=None):
        """Observation, info and reward of every env; observation noise is drawn for ``rows`` only (all by
        default; the envs just reset, whose reward terms are 0), whose envs' info masks are True."""
        n = self.num_envs
        buf = np.empty((n, 21))
        obs = np.empty((n, 15), dtype=np.float32)
        reward = np.empty(n)
        terms = np.empty((n, 4))
        self._observe_fn(
            self._q,
            self._qd,
            self._reference_rows(),
            torque,
            clipped,
            previous,
            inside,
            self._k,
            self._weights,
            self._inertia,
            self._sigma,
            self._tolerance,
            self.config.reward_scale,
            self._penalty_steps,
            buf,
            obs,
            reward,
            terms,
        )
        if rows is not None:
            terms[:] = 0.0
        if self._noisy:
            self._add_noise(buf, obs, rows)
        if self._measured is not None:
            self._delay_measurements(obs, rows)
        if self.config.tracking_features:
            obs = self._featured(obs, rows)
        if self._keeps_obs and rows is None:
            self._last_obs = obs.copy()
        values = {
            "t": self._k * self.dt,
            "q": buf[:, 0:3],
            "qd": buf[:, 3:6],
            "q_des": buf[:, 6:9],
            "qd_des": buf[:, 9:12],
            "qdd_des": buf[:, 12:15],
            "tracking_error": buf[:, 15:18],
            "torque": buf[:, 18:21],
            "saturated": saturated,
            "diverged": diverged,
        }
        valid = np.ones(n, dtype=bool)
        if rows is not None:
            valid[:] = False
            valid[rows] = True
        info = {}
        for key in _INFO_KEYS:
            info[key] = values[key]
            info["_" + key] = valid.copy()
        info["reward_terms"] = {key: terms[:, j] for j, key in enumerate(REWARD_TERMS)}
        info["reward_terms"].update({"_" + key: valid.copy() for key in REWARD_TERMS})
        info["_reward_terms"] = valid.copy()
        return obs, info, reward
