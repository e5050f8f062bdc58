"""ScaraRRP-v0 through the RL libraries of the ``integrations`` extra, driven as their users drive it.

TorchRL makes the env by its id (``GymEnv``, which passes ``frameskip`` and retries without it on the
env's "unexpected keyword argument" error) or wraps a made one (``GymWrapper``); skrl wraps the single and
the batched env (``wrap_env``). Each test holds what the library returns to what the env itself returns
for the same actions (observations and rewards bit-equal, the horizon's truncation on its step), not only
that the calls ran. The code blocks of ``docs/integrations/`` run as written there, with only their step
budget made small: the short ones in this process, the training scripts in a fresh interpreter (as a user
runs them), in a temporary directory. A library that is not installed skips its tests
(``pip install -c constraints.txt -e ".[integrations]"`` installs them).
"""

from __future__ import annotations

import csv
import math
import os
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401  (registers ScaraRRP-v0)

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "integrations"
HORIZON = 0.02  # s
STEPS = 20  # of 1 ms: the episode's length at HORIZON


def python_blocks(page: str) -> list[str]:
    """The ```python blocks of a page of ``docs/integrations/``, in order."""
    return re.findall(r"```python\n(.*?)```", (DOCS / page).read_text(), re.S)


def with_small_budget(code: str, line: str, small: str) -> str:
    """``code`` with its budget ``line`` (which must appear once, as written) replaced by ``small``."""
    assert code.count(line) == 1, f"the page's budget line changed: {line!r}"
    return code.replace(line, small)


def run_script(code: str, cwd: Path) -> None:
    """``code`` as a script in a fresh interpreter that imports this checkout's ``sarf_gym``."""
    script = cwd / "page.py"
    script.write_text(code)
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    # one torch thread: on 2 cores shared with other work, two threads made the tiny PPO updates ~10x slower
    env = {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, str(script)], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]


def benchmark_rms(out: Path) -> dict[str, list[float]]:
    """``rms_error`` of each joint of each agent in a benchmark's ``metrics.csv``."""
    rms: dict[str, list[float]] = {}
    with open(out / "metrics.csv") as f:
        for row in csv.DictReader(f):
            if row["metric"] == "rms_error":
                rms.setdefault(row["agent"], []).append(float(row["value"]))
    return rms


def random_actions(n: int, seed: int = 0, arms: int | None = None) -> np.ndarray:
    shape = (n, 3) if arms is None else (n, arms, 3)
    return np.random.default_rng(seed).uniform(-1.0, 1.0, shape).astype(np.float32)


def gym_episode(actions: np.ndarray, **options):
    """What ``gym.make("ScaraRRP-v0", **options)`` itself returns for ``actions`` (stopping at the episode's
    end): the observations (reset's first), rewards, terminated and truncated flags, and the env."""
    env = gym.make("ScaraRRP-v0", **options)
    obs, _ = env.reset(seed=0)
    observations, rewards, terminated, truncated = [obs], [], [], []
    for action in actions:
        obs, reward, term, trunc, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        terminated.append(term)
        truncated.append(trunc)
        if term or trunc:
            break
    return np.array(observations), np.array(rewards), np.array(terminated), np.array(truncated), env


def assert_observations_valid(observations: np.ndarray, space: gym.spaces.Box) -> None:
    assert observations.dtype == np.float32 and observations.shape[-1:] == space.shape
    assert np.isfinite(observations).all()
    assert all(space.contains(obs) for obs in observations.reshape(-1, *space.shape))


def assert_truncated_at_the_horizon(terminated: np.ndarray, truncated: np.ndarray, steps: int = STEPS) -> None:
    """One episode's flags, one per step: never terminated, truncated on its last step only."""
    assert terminated.shape == truncated.shape == (steps,)
    assert not terminated.any()
    assert truncated.tolist() == [False] * (steps - 1) + [True]


# --- TorchRL --------------------------------------------------------------------------------------------


@pytest.fixture
def torchrl_envs():
    pytest.importorskip("torchrl")
    import torchrl.envs

    return torchrl.envs


def action_feeder(actions: np.ndarray):
    """A TorchRL policy that writes ``actions`` one per call into the tensordict."""
    import torch

    remaining = iter(actions)

    def policy(tensordict):
        tensordict["action"] = torch.as_tensor(next(remaining))
        return tensordict

    return policy


def test_torchrl_makes_the_env_by_its_id_with_the_gymnasium_spaces_as_specs(torchrl_envs):
    """The issue's call, ``GymEnv("ScaraRRP-v0")``, with no option: TorchRL's ``frameskip`` is refused in
    the words it retries on, and the specs are the env's spaces."""
    import torch
    from torchrl.envs.utils import check_env_specs

    with pytest.raises(TypeError, match="got an unexpected keyword argument 'frameskip'"):
        gym.make("ScaraRRP-v0", frameskip=1)  # what TorchRL passes first, and the words it retries without it on
    env = torchrl_envs.GymEnv("ScaraRRP-v0")
    assert env.wrapper_frame_skip == 1
    space = gym.make("ScaraRRP-v0").observation_space
    observation = env.observation_spec["observation"]
    assert observation.shape == (15,) and observation.dtype == torch.float32
    assert np.array_equal(observation.space.low.numpy(), space.low)
    assert np.array_equal(observation.space.high.numpy(), space.high)
    assert env.action_spec.shape == (3,) and env.action_spec.dtype == torch.float32
    assert env.action_spec.space.low.tolist() == [-1.0] * 3 and env.action_spec.space.high.tolist() == [1.0] * 3
    assert env.reward_spec.shape == (1,)
    assert set(env.done_spec.keys()) == {"done", "terminated", "truncated"}
    check_env_specs(env)  # a short rollout whose data match the specs
    rollout = env.rollout(5)  # the default horizon (5 s) is far: no step ends the episode
    assert rollout.batch_size == (5,) and not rollout["next", "done"].any()


def test_torchrl_rollout_is_the_envs_own_episode_truncated_at_the_horizon(torchrl_envs):
    actions = random_actions(STEPS + 5)
    env = torchrl_envs.GymEnv("ScaraRRP-v0", horizon=HORIZON)
    rollout = env.rollout(STEPS + 5, action_feeder(actions))  # stops at the episode's end
    observations, rewards, terminated, truncated, reference = gym_episode(actions, horizon=HORIZON)

    assert rollout.batch_size == (STEPS,)
    assert np.array_equal(rollout["observation"][0].numpy(), observations[0])
    assert np.array_equal(rollout["next", "observation"].numpy(), observations[1:])
    assert_observations_valid(rollout["next", "observation"].numpy(), reference.observation_space)
    reward = rollout["next", "reward"].squeeze(-1).numpy()
    assert reward.dtype == np.float32 and np.array_equal(reward, rewards.astype(np.float32))
    assert (reward < 0).all()  # a tracking error from rest costs on every step
    flags = {key: rollout["next", key].squeeze(-1).numpy() for key in ("terminated", "truncated", "done")}
    assert_truncated_at_the_horizon(flags["terminated"], flags["truncated"])
    assert np.array_equal(flags["done"], flags["truncated"]) and truncated[-1] and not terminated.any()


def test_torchrl_frame_skip_is_done_by_torchrl_after_the_env_refuses_frameskip(torchrl_envs):
    skip = 2
    actions = random_actions(STEPS // skip + 3)
    env = torchrl_envs.GymEnv("ScaraRRP-v0", frame_skip=skip, horizon=HORIZON)
    assert env.wrapper_frame_skip == skip  # TorchRL's own repeat: the env got no frameskip option
    rollout = env.rollout(STEPS, action_feeder(actions))
    observations, rewards, _, _, _ = gym_episode(np.repeat(actions, skip, axis=0), horizon=HORIZON)

    assert rollout.batch_size == (STEPS // skip,)
    assert np.array_equal(rollout["next", "observation"].numpy(), observations[skip::skip])
    summed = rewards.reshape(-1, skip).sum(axis=1)
    assert np.allclose(rollout["next", "reward"].squeeze(-1).numpy(), summed, rtol=1e-6, atol=0)
    assert_truncated_at_the_horizon(
        rollout["next", "terminated"].squeeze(-1).numpy(), rollout["next", "truncated"].squeeze(-1).numpy(), STEPS // skip
    )


def test_torchrl_wraps_a_made_env_with_the_tracking_features(torchrl_envs):
    from torchrl.envs.utils import check_env_specs

    made = gym.make("ScaraRRP-v0", scenario="noisy", horizon=HORIZON, tracking_features=True)
    env = torchrl_envs.GymWrapper(made)
    assert env.observation_spec["observation"].shape == (27,)
    check_env_specs(env)
    env.set_seed(0)
    rollout = env.rollout(STEPS + 5)  # random actions from the action spec
    observations = rollout["next", "observation"].numpy()
    assert rollout.batch_size == (STEPS,)
    assert_observations_valid(observations, made.observation_space)
    assert np.allclose(observations[:, 15:18], observations[:, 0:3] - observations[:, 6:9], atol=1e-6)  # e = q - q_d
    assert np.isfinite(rollout["next", "reward"].numpy()).all()
    assert_truncated_at_the_horizon(
        rollout["next", "terminated"].squeeze(-1).numpy(), rollout["next", "truncated"].squeeze(-1).numpy()
    )


def test_torchrl_page_rollout_runs_to_the_horizon(torchrl_envs):
    namespace: dict = {}
    exec(python_blocks("torchrl.md")[0], namespace)
    rollout = namespace["rollout"]
    assert rollout.batch_size == (50,) and rollout["next", "observation"].shape == (50, 27)  # horizon=0.05
    assert rollout["next", "truncated"][-1].item() and not rollout["next", "terminated"].any()
    assert math.isfinite(rollout["next", "reward"].sum().item())


def test_torchrl_page_serial_env_steps_four_arms_to_the_horizon(torchrl_envs):
    namespace: dict = {}
    exec(python_blocks("torchrl.md")[2], namespace)
    rollout = namespace["rollout"]
    assert rollout.batch_size == (4, 50)
    assert rollout["next", "truncated"][:, -1].all() and not rollout["next", "truncated"][:, :-1].any()
    assert np.isfinite(rollout["next", "observation"].numpy()).all()


def test_torchrl_page_trains_a_policy_that_the_benchmark_evaluates_beside_pd(torchrl_envs, tmp_path):
    code = with_small_budget(
        python_blocks("torchrl.md")[1],
        "TOTAL_FRAMES, FRAMES_PER_BATCH, EPOCHS, MINIBATCH = 2_000_000, 5_000, 10, 250",
        "TOTAL_FRAMES, FRAMES_PER_BATCH, EPOCHS, MINIBATCH = 200, 200, 1, 100",
    )
    run_script(code, tmp_path)
    rms = benchmark_rms(tmp_path / "my-results")
    assert set(rms) == {"torchrl-ppo", "pd"}
    assert all(len(joints) == 3 and all(math.isfinite(v) and v > 0 for v in joints) for joints in rms.values())
    assert "| torchrl-ppo |" in (tmp_path / "my-results" / "summary.md").read_text()


# --- skrl -----------------------------------------------------------------------------------------------


@pytest.fixture
def wrap_env():
    pytest.importorskip("torch")
    pytest.importorskip("skrl")
    from skrl.envs.wrappers.torch import wrap_env

    return wrap_env


def test_skrl_wraps_the_single_env_and_steps_it_as_the_env_does(wrap_env):
    import torch

    actions = random_actions(STEPS)
    observations, rewards, _, _, reference = gym_episode(actions, horizon=HORIZON)
    env = wrap_env(gym.make("ScaraRRP-v0", horizon=HORIZON))
    assert type(env).__name__ == "GymnasiumWrapper" and env.num_envs == 1
    assert env.observation_space == reference.observation_space and env.action_space == reference.action_space

    obs, _ = env.reset()
    assert obs.shape == (1, 15) and obs.dtype == torch.float32 and np.array_equal(obs[0].numpy(), observations[0])
    terminated, truncated = [], []
    for k, action in enumerate(actions):
        obs, reward, term, trunc, info = env.step(torch.as_tensor(action).unsqueeze(0))
        assert obs.shape == (1, 15) and reward.shape == term.shape == trunc.shape == (1, 1)
        assert reward.dtype == torch.float32 and term.dtype == trunc.dtype == torch.bool
        assert np.array_equal(obs[0].numpy(), observations[k + 1])
        assert reward.item() == np.float32(rewards[k]) and reward.item() < 0
        assert info["t"] == pytest.approx((k + 1) * 1e-3)
        terminated.append(term.item())
        truncated.append(trunc.item())
    assert_truncated_at_the_horizon(np.array(terminated), np.array(truncated))
    assert_observations_valid(obs.numpy(), reference.observation_space)
    restarted, _ = env.reset()  # as skrl's trainer does after a single env's episode ends
    assert np.array_equal(restarted[0].numpy(), observations[0])


@pytest.mark.parametrize("autoreset_mode", ["same_step", "next_step"])
def test_skrl_wraps_the_batched_env_and_its_arms_restart_at_the_horizon(wrap_env, autoreset_mode):
    import torch

    arms = 4
    actions = random_actions(STEPS, arms=arms)
    batched = gym.make_vec(
        "ScaraRRP-v0", num_envs=arms, vectorization_mode="vector_entry_point", horizon=HORIZON, autoreset_mode=autoreset_mode
    )
    env = wrap_env(batched)
    assert env.num_envs == arms and env.observation_space == batched.single_observation_space
    observations, rewards, _, _, reference = gym_episode(actions[:, 0], horizon=HORIZON)  # arm 0 alone

    first, _ = env.reset()
    assert first.shape == (arms, 15) and np.array_equal(first[0].numpy(), observations[0])
    terminated, truncated = [], []
    for k in range(STEPS):
        obs, reward, term, trunc, info = env.step(torch.as_tensor(actions[k]))
        assert obs.shape == (arms, 15) and reward.shape == term.shape == trunc.shape == (arms, 1)
        assert reward.dtype == torch.float32 and (reward < 0).all()
        assert reward[0].item() == np.float32(rewards[k])  # arm 0 is the single env, bit for bit
        if k < STEPS - 1:
            assert np.array_equal(obs[0].numpy(), observations[k + 1])
        terminated.append(term.numpy().ravel())
        truncated.append(trunc.numpy().ravel())
    for arm in range(arms):
        assert_truncated_at_the_horizon(np.array(terminated)[:, arm], np.array(truncated)[:, arm])
    if autoreset_mode == "same_step":  # the arms restart in the step that ends their episode
        assert np.array_equal(obs.numpy(), first.numpy())
        assert np.array_equal(info["final_obs"][0], observations[-1])
        assert_observations_valid(info["final_obs"], reference.observation_space)
    else:  # the arms restart in the next step, which ignores the actions and pays nothing
        assert np.array_equal(obs[0].numpy(), observations[-1])
        obs, reward, term, trunc, _ = env.step(torch.as_tensor(actions[0]))
        assert np.array_equal(obs.numpy(), first.numpy())
        assert (reward == 0).all() and not term.any() and not trunc.any()
    assert_observations_valid(obs.numpy(), reference.observation_space)


def test_skrl_page_single_env_runs_to_the_horizon(wrap_env):
    namespace: dict = {}
    exec(python_blocks("skrl.md")[0], namespace)
    assert namespace["truncated"].item() and not namespace["terminated"].item()
    observation = namespace["observation"].numpy()
    assert_observations_valid(observation, gym.make("ScaraRRP-v0", scenario="noisy").observation_space)


def test_skrl_page_trains_ppo_on_the_batched_env_and_the_benchmark_evaluates_it(wrap_env, tmp_path):
    training, benchmark = python_blocks("skrl.md")[1:3]
    code = with_small_budget(training, "TIMESTEPS, ROLLOUTS = 200_000, 1_024", "TIMESTEPS, ROLLOUTS = 64, 32")
    run_script(code + "\n" + benchmark, tmp_path)
    assert list((tmp_path / "runs" / "scara-ppo").glob("*_PPO/checkpoints/agent_*.pt"))
    rms = benchmark_rms(tmp_path / "my-results")
    assert set(rms) == {"skrl-ppo", "pd"}
    assert all(len(joints) == 3 and all(math.isfinite(v) and v > 0 for v in joints) for joints in rms.values())


# --- the extra ------------------------------------------------------------------------------------------


def test_the_integrations_extra_pins_what_constraints_txt_pins_and_what_is_installed():
    from packaging.requirements import Requirement

    declared = re.search(r"^integrations = \[(.*)\]$", (ROOT / "pyproject.toml").read_text(), re.M)  # no tomllib on 3.10
    extra = {r.name: r for r in map(Requirement, re.findall(r'"([^"]+)"', declared.group(1)))}
    pinned = dict(
        line.split("==")
        for line in (ROOT / "constraints.txt").read_text().splitlines()
        if "==" in line and not line.startswith("#")
    )
    assert set(extra) == {"torchrl", "tensordict", "skrl", "tianshou", "torch"}
    for name, requirement in extra.items():
        assert requirement.specifier.contains(pinned[name]), name  # torch: the pinned CPU wheel, 2.13.0
        try:
            installed = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue  # the extra is not installed: the library's tests skip
        assert requirement.specifier.contains(installed.split("+")[0]) and installed.startswith(pinned[name]), name


@pytest.fixture(scope="module")
def tianshou_envs():
    return pytest.importorskip("tianshou.env")


def test_tianshou_vector_env_steps_as_the_envs_themselves(tianshou_envs):
    """DummyVectorEnv of two gym.make factories: the same observations, rewards and truncation as the envs
    made directly, seeded alike, for the same actions. (Tianshou's ``seed`` resets each env with its seed;
    the ``reset`` after it starts the next episode of that seeded stream.)"""
    make = lambda: gym.make("ScaraRRP-v0", scenario="noisy", horizon=HORIZON)  # noqa: E731
    envs = tianshou_envs.DummyVectorEnv([make, make])
    envs.seed([3, 4])
    obs, _ = envs.reset()
    direct = [make(), make()]
    for env, seed in zip(direct, (3, 4)):
        env.reset(seed=seed)
    first = [env.reset()[0] for env in direct]
    np.testing.assert_array_equal(obs, np.stack(first))
    assert obs.dtype == np.float32 and obs.shape == (2, 15)
    rng = np.random.default_rng(0)
    for step in range(1, STEPS + 1):
        action = rng.uniform(-1, 1, (2, 3)).astype(np.float32)
        obs, reward, terminated, truncated, _ = envs.step(action)
        results = [env.step(a) for env, a in zip(direct, action)]
        np.testing.assert_array_equal(obs, np.stack([r[0] for r in results]))
        np.testing.assert_array_equal(reward, [r[1] for r in results])
        assert np.all(np.isfinite(obs)) and not terminated.any()
        assert truncated.all() == (step == STEPS)


def test_tianshou_page_evaluates_pd_on_two_arms(tianshou_envs, capsys):
    (code,) = python_blocks("tianshou.md")
    exec(compile(with_small_budget(code, "horizon=0.5)", "horizon=0.05)"), "tianshou.md", "exec"), {})
    returns = np.array([float(v) for v in re.findall(r"[-\d.e]+", capsys.readouterr().out)])
    assert returns.shape == (2,) and np.all(np.isfinite(returns)) and np.all(returns < 0)
