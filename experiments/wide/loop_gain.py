"""The policy's position gain seen through the arm's inertia, at each decision of one episode:

    python experiments/wide/loop_gain.py DIR... [--scenario multi-sine]

At every decision (each hold: 10 ms for the labels) after 1 s, J = d torque / d q (3 x 3, N m per rad or
m: central differences of 1e-5 on the observed q, the reference, the previous action, the agent's memory
(error integral, last velocity) and the rest held)
and the spectral radius of
M(q)^-1 J (1/s^2), what the policy's stiffness does to the arm's acceleration. A model-based law
(torque = M(q) k_p e + ...) keeps it at k_p wherever the arm is; a policy that does not scale its gain
with M(q) gets its largest loop gain where the arm is lightest (q2 near 0, det M smallest). Printed by q2
bin, and for the decisions at which the torque reverses against those at which it does not.
"""

import argparse

import numpy as np

from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.rl.sb3_agent import SB3Agent, deterministic_action

BINS = np.array([-1.5, -0.5, -0.1, 0.3, 0.7, 1.1, 1.5, 2.5])


def action_at(agent, obs):
    """The normalised torque the agent decides at ``obs``: its policy's action, through its action map if it has
    one (an acceleration command, ``sarf_gym.rl.action_maps``)."""
    x = agent.policy_input(obs)
    x = x if agent.normalizer is None else agent.normalizer.normalize_obs(x)
    action = np.asarray(deterministic_action(agent._policy, x, agent._device, agent._forward), dtype=np.float32).reshape(3)
    if agent.action_map is not None:
        action = agent.action_map.torque(obs[None], action[None])[0]
    return action.astype(float)


MEMORY = ("_previous", "_integral", "_observed_velocity")


def _memory(agent):
    return {name: None if getattr(agent, name) is None else np.copy(getattr(agent, name)) for name in MEMORY}


def _restore(agent, memory):
    for name, value in memory.items():
        setattr(agent, name, None if value is None else value.copy())


def loop_gains(path, scenario):
    env = make_eval_env(scenario, 0, "reference")
    agent = SB3Agent.load(path, env=env)
    observations, previous, decide = [], [], agent.policy_input

    def recording(obs):  # the decision's observation and the memory it sees: previous action, integral, velocity
        observations.append(obs.copy())
        previous.append(_memory(agent))
        return decide(obs)

    agent.policy_input = recording
    traj = rollout(env, agent, 0)
    agent.policy_input = decide
    plant, limit = env.unwrapped.plant, np.asarray(traj.torque_limit, dtype=float)
    radius, q2 = [], []
    for obs, prev in zip(observations, previous):
        jac = np.empty((3, 3))
        for j in range(3):
            columns = []
            for sign in (1, -1):
                shifted = obs.copy()
                shifted[j] += sign * 1e-5
                _restore(agent, prev)  # policy_input advances the integral and the last velocity
                columns.append(action_at(agent, shifted))
            jac[:, j] = (columns[0] - columns[1]) / 2e-5 * limit
        q = obs[0:3].astype(float)
        radius.append(max(abs(np.linalg.eigvals(np.linalg.solve(plant.mass_matrix(q), -jac)))))
        q2.append(q[1])
    held = np.asarray(traj.torque)[:: agent.action_repeat][: len(radius)] / limit
    inc = np.diff(held, axis=0)
    reverses = np.r_[False, (np.sign(inc[1:]) != np.sign(inc[:-1])).any(axis=1), False][: len(radius)]
    decisions_per_s = round(1.0 / (env.unwrapped.config.dt * agent.action_repeat))
    return np.asarray(radius), np.asarray(q2), reverses, decisions_per_s


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+")
    parser.add_argument("--scenario", default="multi-sine")
    args = parser.parse_args(argv)
    for path in args.paths:
        radius, q2, reverses, decisions_per_s = loop_gains(path, args.scenario)
        after = np.arange(len(radius)) >= decisions_per_s  # after 1 s
        print(f"{path} ({args.scenario}): median spectral radius of M^-1 J [1/s^2] by q2 bin")
        for lo, hi in zip(BINS[:-1], BINS[1:]):
            m = after & (q2 >= lo) & (q2 < hi)
            if m.any():
                print(
                    f"  q2 in [{lo:+.1f}, {hi:+.1f}): {np.median(radius[m]):8.0f}  ({m.sum()} decisions, "
                    f"{reverses[m].mean():.0%} reversing)"
                )
        for name, m in (("reversing", after & reverses), ("not reversing", after & ~reverses)):
            if m.any():
                print(f"  {name:13s}: {np.median(radius[m]):8.0f}  ({m.sum()} decisions)")


if __name__ == "__main__":
    main()
