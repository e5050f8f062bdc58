"""The acceleration action (``action_map: inverse-dynamics``): the map's physics, its rows, the training env against
the trained agent, and the refusals."""

import json

import numpy as np
import pytest

from sarf_gym.evaluation import make_eval_env
from sarf_gym.rl.action_maps import InverseDynamicsMap, check_action_map
from sarf_gym.rl.agent_files import rehash
from sarf_gym.rl.sb3_agent import SB3Agent
from sarf_gym.tasks.scenarios import make_config

SPEC = {"tracking_features": True, "feature_scales": [0.01, 0.1], "observe_previous_action": True}


@pytest.fixture(scope="module")
def nominal():
    config = make_config("paper-disturbed")
    return config.nominal_plant(), np.asarray(config.torque_limit)


def test_the_torque_is_the_nominal_inverse_dynamics_of_the_commanded_acceleration(nominal):
    """Below saturation ``M̂(q)^-1 (tau - Ĉ(q, q') q' - Ĝ - F̂(q')) = a_lim a`` at every state: a uniform
    gain in the action is a stiffness that follows the inertia (what a model-based law's M(q) K gives)."""
    plant, limit = nominal
    inverse = InverseDynamicsMap(plant, limit)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1.0, 1.0, (200, 15)).astype(np.float32)
    obs[:, 0:3] *= np.pi
    action = rng.uniform(-0.02, 0.02, (200, 3)).astype(np.float32)
    torque = inverse.torque(obs, action).astype(np.float64) * limit
    assert np.abs(torque / limit).max() < 1.0  # none saturated
    q, qd = obs[:, 0:3].astype(float), obs[:, 3:6].astype(float)
    rest = (plant.coriolis_matrix(q, qd) @ qd[..., None])[..., 0] + plant.gravity(q) + plant.friction(qd, 0.0)
    acceleration = np.linalg.solve(plant.mass_matrix(q), (torque - rest)[..., None])[..., 0]
    # float32 torques, through an inverse whose condition number reaches about 50 near q2 = 0
    np.testing.assert_allclose(acceleration, inverse.acceleration_limit * action, rtol=1e-4, atol=2e-4)
    assert np.all(inverse.acceleration_limit == 400.0)


def test_commands_and_torques_saturate_at_their_limits(nominal):
    inverse = InverseDynamicsMap(*nominal)
    obs = np.zeros((3, 15), dtype=np.float32)
    obs[2, 1] = 1.3  # at rest: no C or F
    big = inverse.torque(obs, np.float32([[3.0, -2.0, 9.0], [1.0, -1.0, 1.0], [1.0, 0.0, -0.1]]))
    np.testing.assert_array_equal(big[0], big[1])  # the command is clipped to [-1, 1] first
    assert big.dtype == np.float32 and np.abs(big).max() == 1.0
    m3, g = nominal[0].m3, nominal[0].g  # joint 3 at rest: m3 (a_lim a - g), normalised
    np.testing.assert_allclose(big[2, 2], m3 * (-0.1 * inverse.acceleration_limit[2] - g) / nominal[1][2], rtol=1e-6)


def test_a_rows_torque_does_not_depend_on_the_other_rows(nominal):
    inverse = InverseDynamicsMap(*nominal)
    rng = np.random.default_rng(1)
    obs = rng.uniform(-2, 2, (33, 27)).astype(np.float32)
    action = rng.uniform(-1.2, 1.2, (33, 3)).astype(np.float32)
    rows = np.concatenate([inverse.torque(obs[i : i + 1], action[i : i + 1]) for i in range(33)])
    np.testing.assert_array_equal(inverse.torque(obs, action), rows)


class _FixedPolicy:
    def __init__(self, size, seed=0):
        self.weights = np.random.default_rng(seed).normal(0, 0.3, (3, size))

    def predict(self, x, deterministic=True):
        x = np.asarray(x, float)
        return (np.tanh(x @ self.weights.T) * 1.2).astype(np.float32), None  # some beyond +-1


@pytest.mark.parametrize("scenario", ["paper-disturbed", "noisy"])
@pytest.mark.integration
def test_the_agent_applies_the_torques_its_batched_training_env_applied(scenario):
    """Three batched arms at 100 Hz under :class:`InverseDynamicsActions` against three :class:`SB3Agent`
    on the standard env at 100 Hz, through two autoresets (0.3 s episodes): the same observations bit for
    bit (so the same torques, the map applied at each new episode's first observation, and the agent's
    previous action the torque its training env observed)."""
    from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
    from sarf_gym.rl.vec_env import InverseDynamicsActions, SB3VecEnv

    slow = {"dt": 0.01, "substeps": 10, "horizon": 0.3}
    policy = _FixedPolicy(30)
    venv = InverseDynamicsActions(
        SB3VecEnv(ScaraRRPVectorEnv(num_envs=3, autoreset_mode="same_step", scenario=scenario, start="random", **slow, **SPEC))
    )
    venv.seed(7)
    obs = venv.reset()
    batched = [obs[:, :15].copy()]
    for _ in range(80):
        obs, _, dones, _ = venv.step(policy.predict(obs)[0])
        batched.append(obs[:, :15].copy())  # where an arm's episode ended: its next episode's first observation
    for arm in range(3):
        env = make_eval_env(scenario, 0, "random", **slow)
        agent = SB3Agent(env, policy, action_repeat=1, observation=SPEC, action_map="inverse-dynamics")
        obs, info = env.reset(seed=7 + arm)
        agent.reset()
        single = [obs]
        resets = 0
        for _ in range(80):
            obs, _, terminated, truncated, info = env.step(agent.act(obs, info))
            if terminated or truncated:
                obs, info = env.reset()
                agent.reset()
                resets += 1
            single.append(obs)
        assert resets == 2
        np.testing.assert_array_equal(np.array(single), np.array(batched)[:, arm])


def test_bad_action_maps_are_refused_before_training(tmp_path):
    from sarf_gym.rl.training import train

    cases = [
        ({"action_map": "torque"}, True, r"action_map must be null or one of \['inverse-dynamics'\], got 'torque'"),
        ({"action_map": "inverse-dynamics"}, False, "action_map: inverse-dynamics trains only on the batched env"),
        (
            {
                "action_map": "inverse-dynamics",
                "env_wrapper": [
                    {"sarf_gym.rl.wrappers.ResidualAction": {"base": "smc-sat"}},
                    {"sarf_gym.rl.wrappers.ActionRepeat": {"repeat": 10}},
                ],
                "env_kwargs": {"scenario": "randomised", "tracking_features": True},
            },
            True,
            "maps a policy's whole action; a residual adds to a base's",
        ),
        (
            {
                "action_map": "inverse-dynamics",
                "env_kwargs": {"scenario": "randomised", "tracking_features": True, "invariant_positions": True},
            },
            True,
            "reads q from the observation, which invariant_positions hides",
        ),
    ]
    for overrides, batched, message in cases:
        with pytest.raises(ValueError, match=message):
            train("ppo", hyperparams="ppo-tracking", timesteps=64, out=tmp_path, batched=batched, hyperparam_overrides=overrides)
    assert not any(tmp_path.iterdir())
    with pytest.raises(ValueError, match="action_map must be null or one of"):
        check_action_map(1)


@pytest.mark.integration
def test_a_trained_agent_records_its_map_loads_with_it_is_evaluated_with_it_and_warm_starts_only_with_it(tmp_path):
    from sarf_gym.rl.training import WarmStartError, train

    tiny = {"eval_freq": 10**9, "progress_bar": False, "batched": True, "timesteps": 256}
    path = train(
        "ppo",
        hyperparams="ppo-tracking",
        out=tmp_path,
        label="ppo-acceleration",
        hyperparam_overrides={"action_map": "inverse-dynamics", "n_envs": 2},
        **tiny,
    )
    meta = json.loads((path / "metadata.json").read_text())
    assert meta["action_map"] == "inverse-dynamics"
    env = make_eval_env("paper-disturbed", 0)
    agent = SB3Agent.load(path, env=env)
    assert isinstance(agent.action_map, InverseDynamicsMap)
    from sarf_gym.evaluation.benchmark import Episode, build_agent

    evaluated, _ = build_agent(Episode("ppo-acceleration", str(path), "paper-disturbed", "reference", 0), env)
    assert isinstance(evaluated.action_map, InverseDynamicsMap)  # the main job's agent too
    with pytest.raises(WarmStartError, match="its action_map is 'inverse-dynamics', this training's None"):
        train(
            "ppo",
            hyperparams="ppo-tracking",
            out=tmp_path,
            label="ppo-torque",
            trained_agent=path,
            hyperparam_overrides={"n_envs": 2},
            **tiny,
        )
    train(
        "ppo",
        hyperparams="ppo-tracking",
        out=tmp_path,
        label="ppo-acceleration-again",
        trained_agent=path,
        hyperparam_overrides={"action_map": "inverse-dynamics", "n_envs": 2},
        **tiny,
    )
    meta["action_map"] = "newton"
    (path / "metadata.json").write_text(json.dumps(meta))
    rehash(path)  # the manifest rewritten to match: the content's own check refuses it
    with pytest.raises(ValueError, match=r"action_map must be null or one of \['inverse-dynamics'\], got 'newton'"):
        SB3Agent.load(path, env=env)
    with pytest.raises(ValueError, match="maps a policy's whole action"):
        SB3Agent(env, _FixedPolicy(15), residual={"base": "smc-sat", "scale": 0.05}, action_map="inverse-dynamics")
