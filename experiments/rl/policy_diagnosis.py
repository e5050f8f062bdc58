"""What a trained tracking policy learned, from its saved files and one benchmark episode (why TD3 failed where
SAC tracked: ``docs/tried.md``, "An equal tuning budget, and why TD3 fails").

    python experiments/rl/policy_diagnosis.py agents/models/td3-tracking/randomised/seed0 agents/models/sac-tracking/...

Per agent, on paper-disturbed from the reference start (seed 0): the worst-joint RMS error after 1 s, the
torque reversals per second, the mean |increment| of the held action per 10 ms; along the episode after 1 s,
the policy's sensitivity to its own previous action (the spectral radius of d action / d previous action:
1 makes the policy an integrator of whatever perturbs its action) and to the tracking error (mean diagonal
of d action / d e, in torque fraction per rad or m); and from its observation normalisation, the spread of
the joint positions and errors it saw in training (what its replay data or rollouts held).
"""

import sys

import numpy as np
import torch

from sarf_gym.evaluation import make_eval_env
from sarf_gym.evaluation.metrics import episode_metrics
from sarf_gym.evaluation.rollout import rollout
from sarf_gym.rl.sb3_agent import SB3Agent

PREVIOUS_ACTION = slice(27, 30)  # the last 3 entries of the featured observation
ERROR = slice(15, 18)  # e = q - q_des


def deterministic_actor(model):
    """The policy's mean action, differentiable (``model`` an SB3 model, or a saved agent's policy)."""
    policy = model.policy
    name = type(policy).__name__
    if name == "TD3Policy":
        return lambda x: policy.actor(x)
    if name == "SACPolicy":
        return lambda x: policy.actor(x, deterministic=True)
    return lambda x: policy.get_distribution(x).distribution.mean.clamp(-1, 1)


def diagnose(path) -> dict:
    env = make_eval_env("paper-disturbed", 0, "reference")
    agent = SB3Agent.load(path, env=env)
    inputs, featured = [], agent.policy_input
    agent.policy_input = lambda obs: inputs.append(featured(obs)) or inputs[-1]
    torch.set_num_threads(1)
    traj = rollout(env, agent, 0)
    metrics = episode_metrics(traj)
    u = np.asarray(traj.torque) / np.asarray(traj.torque_limit)
    norm = agent.normalizer
    mean, std = norm.obs_rms.mean, np.sqrt(norm.obs_rms.var + norm.epsilon)
    actor = deterministic_actor(agent.model)
    loop, gain = [], []
    for x in np.asarray(inputs)[100::10]:  # after 1 s, every 10th decision
        z = torch.tensor((x - mean) / std, dtype=torch.float32)
        jac = torch.autograd.functional.jacobian(lambda v: actor(v[None])[0], z).numpy() / std
        loop.append(max(abs(np.linalg.eigvals(jac[:, PREVIOUS_ACTION]))))
        gain.append(np.abs(np.diag(jac[:, ERROR])).mean())
    return {
        "worst_rms_after_1s": max(metrics["rms_error_after_1s"]),
        "reversals_per_s": max(metrics["torque_reversals_per_s"]),
        "mean_abs_increment_per_10ms": float(np.abs(np.diff(u[::10], axis=0)).mean()),
        "previous_action_loop_gain_median": float(np.median(loop)),
        "error_gain_median": float(np.median(gain)),
        "training_q_std": np.sqrt(norm.obs_rms.var[0:3]).round(2).tolist(),
        "training_e_std": std[ERROR].round(2).tolist(),
    }


def main(argv=None) -> None:
    for path in sys.argv[1:] if argv is None else argv:
        d = diagnose(path)
        print(
            f"{path}: rms {d['worst_rms_after_1s']:.3g}, reversals {d['reversals_per_s']:.1f}/s, "
            f"|du| {d['mean_abs_increment_per_10ms']:.4f}/10 ms, loop gain {d['previous_action_loop_gain_median']:.2f}, "
            f"error gain {d['error_gain_median']:.3g}/rad, training q std {d['training_q_std']}, e std {d['training_e_std']}"
        )


if __name__ == "__main__":
    main()
