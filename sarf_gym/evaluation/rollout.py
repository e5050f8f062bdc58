"""The one rollout every agent is scored by, and the one place evaluation envs are built."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

import sarf_gym  # noqa: F401  (registers ScaraRRP-v0)
from sarf_gym.envs.scara_rrp import STEP_BUFFER, ScaraRRPEnv
from sarf_gym.tasks.scenarios import SCENARIOS

__all__ = ["make_eval_env", "rollout", "Trajectory", "EVAL_SCENARIOS", "RANDOM_SCENARIOS", "STARTS"]

#: Scenarios of the benchmark: the paper's two, then the robustness battery no agent is tuned on, and the
#: held-out reference kind (chirp: outside the training family of random sines).
EVAL_SCENARIOS = ("paper-nominal", "paper-disturbed", "payload", "noisy", "multi-sine", "heavy-link", "heavy-payload", "chirp")
#: Scenarios whose outcome depends on the seed (measurement noise): run with several seeds.
RANDOM_SCENARIOS = ("noisy",)
#: Every scenario is run from both starts, reported separately.
STARTS = ("reference", "rest")


def make_eval_env(scenario: str, seed: int | None = None, start: str = "reference", **overrides) -> gym.Env:
    """The evaluation env of ``scenario``: ``gym.make("ScaraRRP-v0")`` with its standard wrappers, started
    ``start``, and its action space seeded. Training callbacks and the benchmark both build envs here."""
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; known scenarios: {list(SCENARIOS)}")
    env = gym.make("ScaraRRP-v0", scenario=scenario, start=start, **overrides)
    if seed is not None:
        env.action_space.seed(seed)
    return env


@dataclass
class Trajectory:
    """One episode. Signals at the control instants ``t[k] = k dt`` for k = 0..T (T + 1 samples);
    ``torque[k]``, ``action[k]``, ``reward[k]``, ``compute_time[k]`` and the telemetry refer to the step
    taken from ``t[k]`` (T samples)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    torque: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    compute_time: np.ndarray
    terminated: bool
    diverged: bool
    torque_limit: tuple
    dt: float
    telemetry: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return len(self.torque)

    @property
    def error(self) -> np.ndarray:
        """Position error ``q - q_d`` at the T step instants (shape (T, 3))."""
        return self.q[:-1] - self.q_des[:-1]

    @property
    def velocity_error(self) -> np.ndarray:
        return self.qd[:-1] - self.qd_des[:-1]

    @property
    def step_times(self) -> np.ndarray:
        return self.t[:-1]


def _stack_telemetry(records: list[dict]) -> dict:
    if not records or not records[0]:
        return {}
    out = {}
    for key, value in records[0].items():
        if isinstance(value, dict):
            out[key] = {k: np.array([r[key][k] for r in records]) for k in value}
        else:
            out[key] = np.array([r[key] for r in records])
    return out


#: The info arrays a trajectory keeps, in the order of :data:`~sarf_gym.envs.scara_rrp.STEP_BUFFER`.
_RECORDED = ("q", "qd", "q_des", "qd_des", "qdd_des", "torque")
#: The wrappers ``gym.make`` adds, which hand a step's ``info`` on as the env returned it.
_INFO_AS_RETURNED = (gym.wrappers.OrderEnforcing, gym.wrappers.PassiveEnvChecker, gym.wrappers.TimeLimit)


def _records_step_buffer(env) -> bool:
    """Whether every ``info`` of ``env`` holds its arrays as views of ScaraRRPEnv's one step buffer (the env
    itself, under wrappers that pass ``info`` on): the rollout then keeps that buffer, one list append and
    one conversion instead of six (about 2 us of a 10-20 us step)."""
    while type(env) in _INFO_AS_RETURNED:
        env = env.env
    return type(env) is ScaraRRPEnv


def _state(info: dict, whole_buffer: bool, reset: bool = False):
    """What the rollout keeps of one ``info``: the step buffer, or the ``_RECORDED`` arrays (a reset's
    ``info`` need not have a torque; a step's must)."""
    if whole_buffer:
        return info["q"].base
    return (*(info[name] for name in _RECORDED[:-1]), info.get("torque") if reset else info["torque"])


def _recorded_arrays(states: list, whole_buffers: bool) -> dict:
    """The ``_RECORDED`` signals: ``(T + 1, 3)`` each, from the reset on, and the torque ``(T, 3)`` of the steps."""
    if whole_buffers:
        record = np.array(states)
        return {name: np.ascontiguousarray(record[1 if name == "torque" else 0 :, STEP_BUFFER[name]]) for name in _RECORDED}
    return {
        name: np.array([state[i] for state in (states[1:] if name == "torque" else states)]) for i, name in enumerate(_RECORDED)
    }


def rollout(env: gym.Env, agent, seed: int | None = None, options: dict | None = None) -> Trajectory:
    """Run one episode of ``agent`` on ``env`` from ``env.reset(seed=seed, options=options)``.

    The agent sees ``(obs, info)`` and returns an action; its ``telemetry`` is recorded each step, and the
    wall time of each ``act`` call is the controller compute time.
    """
    obs, info = env.reset(seed=seed, options=options)
    agent.reset(seed=seed)
    whole = _records_step_buffer(env)
    ts, states = [info["t"]], [_state(info, whole, reset=True)]
    actions, rewards, times, records = [], [], [], []
    terminated = truncated = False
    clock = time.perf_counter
    while not (terminated or truncated):
        start = clock()
        action = agent.act(obs, info)
        times.append(clock() - start)
        records.append(agent.telemetry)
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(action)
        rewards.append(reward)
        ts.append(info["t"])
        states.append(info["q"].base if whole else _state(info, False))
    signals = _recorded_arrays(states, whole)
    base = env.unwrapped
    traj = Trajectory(
        t=np.array(ts),
        **signals,
        action=np.array(actions),
        reward=np.array(rewards),
        compute_time=np.array(times),
        terminated=bool(terminated),
        diverged=bool(info.get("diverged", False)),
        torque_limit=tuple(base.config.torque_limit),
        dt=float(base.dt),
        telemetry=_stack_telemetry(records),
    )
    if hasattr(agent, "frozen_errors"):
        traj.extras["frozen_mse"] = agent.frozen_errors()
    return traj
