"""The RL labels' episodes run together on the batched env: each row's trajectory equals its single rollout's,
every array bit for bit (the timing aside), and the rows equal run_episode's."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from sarf_gym.evaluation.batched_rollout import batched_rollouts, make_batched_eval_env, run_rl_episodes_batched
from sarf_gym.evaluation.benchmark import Episode, build_agent, run_episode, saved_rl_agents
from sarf_gym.evaluation.rollout import make_eval_env, rollout
from sarf_gym.rl.batched_sb3 import BatchedSB3Agents
from sarf_gym.rl.sb3_agent import SB3Agent

MODELS = Path(__file__).resolve().parents[2] / "agents" / "models"
#: retired labels (agents/retired/) keep their observation kinds and bases under test
RL_AGENTS = saved_rl_agents(MODELS, MODELS.parent / "retired")
#: One label per algorithm and per kind of observation and base: the previous action (PPO, SAC, TD3), the
#: error integral, the velocity change, the disturbance estimate at a 5 ms decision, a vectorised base
#: (smc-dob) and a looped one (smc-sat).
SAMPLE = (
    "ppo-tracking",
    "sac-tracking",
    "td3-tracking",
    "ppo-tracking-integral",
    "ppo-tracking-memory",
    "ppo-tracking-estimate-5ms",
    "ppo-residual-smc-dob",
    "ppo-residual-smc-sat",
)


def _episodes(label: str, scenarios, trained_seeds: int = 2) -> list[Episode]:
    return [
        Episode(label, str(path), scenario, start, seed)
        for scenario in scenarios
        for path in RL_AGENTS[label][:trained_seeds]
        for start in ("rest", "reference")
        for seed in ((0, 1) if scenario == "noisy" else (0,))
    ]


def _single_and_batched(jobs, agent_options=None, vectorised_base=None, **overrides):
    """Each episode's single rollout, and the batched rollouts of them all (one scenario)."""
    scenario = jobs[0].scenario

    def agent(episode):
        env = make_eval_env(scenario, episode.seed, episode.start, **overrides)
        agent, _ = build_agent(episode, env)
        if agent_options:  # the same policy and normaliser with other options
            agent = SB3Agent(env, agent.model, normalizer=agent.normalizer, action_repeat=agent.action_repeat, **agent_options)
        return env, agent

    singles = [rollout(*agent(e), e.seed) for e in jobs]
    env = make_batched_eval_env(scenario, len(jobs), **overrides)
    rows = BatchedSB3Agents([agent(e)[1] for e in jobs], vectorised_base)
    batched = batched_rollouts(env, rows, [e.seed for e in jobs], [e.start for e in jobs])
    return singles, batched


def _differences(single, batched) -> list[str]:
    """The fields of two trajectories that differ in a bit, shape or dtype (the timing aside)."""
    out = []
    for field in fields(single):
        a, b = getattr(single, field.name), getattr(batched, field.name)
        if field.name == "compute_time":
            same = a.shape == b.shape
        elif isinstance(a, np.ndarray):
            same = a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
        else:
            same = a == b
        if not same:
            out.append(field.name)
    return out


@pytest.mark.parametrize("label", SAMPLE)
@pytest.mark.parametrize("scenario", ["noisy", "paper-disturbed"])
def test_batched_rollouts_equal_the_single_rollouts_bit_for_bit(label, scenario):
    jobs = _episodes(label, [scenario])
    singles, batched = _single_and_batched(jobs, horizon=0.15)
    assert len(batched) == len(jobs) and singles[0].steps == 150
    assert [_differences(s, b) for s, b in zip(singles, batched)] == [[]] * len(jobs)
    assert not np.array_equal(batched[0].q, batched[-1].q)  # the rows are other episodes (start, seed, policy)


@pytest.mark.parametrize("vectorised", [True, False])
def test_a_smc_dob_base_vectorised_or_looped_gives_each_row_its_bits(vectorised):
    jobs = _episodes("ppo-residual-smc-dob", ["noisy"])
    singles, batched = _single_and_batched(jobs, vectorised_base=vectorised, horizon=0.15)
    assert [_differences(s, b) for s, b in zip(singles, batched)] == [[]] * len(jobs)


def test_rows_that_end_at_different_steps_each_get_their_own_end():
    """A 1 rad position limit: from rest the rows leave it after 224 and 245 steps (or are truncated at the
    horizon), from the reference at the first step; each trajectory stops at its own end."""
    jobs = _episodes("ppo-tracking", ["paper-disturbed"], trained_seeds=3)
    singles, batched = _single_and_batched(jobs, horizon=0.3, position_limit=1.0)
    assert sorted({s.steps for s in singles}) == [1, 224, 245, 300]
    assert {(s.steps, s.terminated) for s in singles} == {(1, True), (224, True), (245, True), (300, False)}
    assert [_differences(s, b) for s, b in zip(singles, batched)] == [[]] * len(jobs)


def test_an_inverse_dynamics_action_map_maps_each_row_as_the_single_agent():
    jobs = _episodes("ppo-tracking", ["noisy"])
    options = {"observation": {"tracking_features": True, "observe_previous_action": True}, "action_map": "inverse-dynamics"}
    singles, batched = _single_and_batched(jobs, options, horizon=0.15)
    assert [_differences(s, b) for s, b in zip(singles, batched)] == [[]] * len(jobs)


def test_agents_of_different_labels_are_refused():
    env = make_eval_env("paper-nominal")
    ppo = build_agent(_episodes("ppo-tracking", ["paper-nominal"])[0], env)[0]
    residual = build_agent(_episodes("ppo-residual-smc-sat", ["paper-nominal"])[0], env)[0]
    with pytest.raises(ValueError, match="agent 1 has another observation"):
        BatchedSB3Agents([ppo, residual])
    with pytest.raises(ValueError, match="not a trained agent's"):
        run_rl_episodes_batched([Episode("pd", None, "paper-nominal", "rest", 0)])


def _rows_without_timing(rows):
    return [row for row in rows if row[5] != "compute_time_per_step_us"]


@pytest.mark.integration
@pytest.mark.parametrize("label", sorted(RL_AGENTS))
def test_run_rl_episodes_batched_returns_run_episodes_rows_and_trajectories(label):
    """Every committed label, whole episodes: two trained seeds, two scenarios, both starts, two noise seeds."""
    jobs = _episodes(label, ["noisy", "paper-disturbed"])
    batched = run_rl_episodes_batched(jobs, keep_trajectory=[i % 2 == 0 for i in range(len(jobs))], build_agent=build_agent)
    for i, (episode, (rows, traj)) in enumerate(zip(jobs, batched)):
        single_rows, single_traj = run_episode(episode, keep_trajectory=True)
        assert _rows_without_timing(rows) == _rows_without_timing(single_rows)
        assert [row[5] for row in rows] == [row[5] for row in single_rows]
        assert (traj is None) == (i % 2 == 1)
        if traj is not None:
            assert _differences(single_traj, traj) == []


def test_a_label_without_a_batched_form_runs_one_episode_at_a_time():
    """Agents that cannot share a batch (here two action repeats) are run as run_episode runs them."""
    jobs = _episodes("ppo-tracking", ["paper-nominal"])[:2]

    def uneven(episode, env):
        agent, train_seed = build_agent(episode, env)
        repeat = 5 if episode is jobs[1] else agent.action_repeat
        options = {"observation": agent.observation, "label": agent.name, "metadata": agent.metadata}
        return SB3Agent(env, agent.model, normalizer=agent.normalizer, action_repeat=repeat, **options), train_seed

    with pytest.raises(ValueError, match="another action_repeat"):
        BatchedSB3Agents([uneven(e, make_eval_env("paper-nominal"))[0] for e in jobs])
    results = run_rl_episodes_batched(jobs, build_agent=uneven)
    for episode, (rows, traj) in zip(jobs, results):
        env = make_eval_env("paper-nominal", episode.seed, episode.start)
        assert _differences(rollout(env, uneven(episode, env)[0], episode.seed), traj) == []
        assert rows[0][:4] == (episode.agent, "paper-nominal", episode.start, 0) and rows[0][7] == "0"


def test_episode_units_group_each_labels_episodes_of_a_scenario_and_leave_the_classical_alone():
    from sarf_gym.evaluation.batched_rollout import episode_units
    from sarf_gym.evaluation.benchmark import episodes

    rl = {label: RL_AGENTS[label][:2] for label in ("ppo-tracking", "sac-tracking")}
    jobs = episodes(["pd", "ppo-tracking", "sac-tracking"], ["paper-nominal", "noisy"], ["rest", "reference"], [0, 1], rl)
    units = episode_units(jobs)
    assert sorted(i for unit in units for i in unit) == list(range(len(jobs)))
    keys = [{(jobs[i].agent, jobs[i].scenario, jobs[i].model is None) for i in unit} for unit in units]
    assert all(len(k) == 1 for k in keys)
    assert [len(unit) for unit in units] == [4, 4, 8, 8] + [1] * 6  # RL batches first; noisy has two seeds
    assert [next(iter(k))[:2] for k in keys[:4]] == [
        ("ppo-tracking", "paper-nominal"),
        ("sac-tracking", "paper-nominal"),
        ("ppo-tracking", "noisy"),
        ("sac-tracking", "noisy"),
    ]


def _battery_episodes(label: str, options: tuple, reference: int, speed: float = 1.0) -> list[Episode]:
    return [
        Episode(label, str(path), "paper-disturbed", start, 0, options=options, reference=reference, reference_speed=speed)
        for path in RL_AGENTS[label][:2]
        for start in ("rest", "reference")
    ]


@pytest.mark.parametrize(
    "label, options, reference, speed",
    [
        ("ppo-tracking-memory", (("sensor_delay", 0.002), ("position_noise", 1e-3)), 0, 1.0),  # minimum-jerk
        ("ppo-tracking-estimate-5ms", (("mass_uncertainty", 0.2), ("disturbance_amplitude", 10.0)), 1, 1.0),
        ("ppo-residual-smc-dob", (("actuator_delay", 0.003), ("friction_scale", 3.0)), 1, 1.5),  # band-limited
        ("ppo-tracking", (("torque_limit", (60.0, 60.0, 60.0)),), 2, 1.0),  # no batched form: one by one
    ],
)
def test_the_batterys_episodes_batched_equal_run_episode(label, options, reference, speed):
    """A battery level's episodes of a label (trained seeds x starts on one held-out reference, with the
    level's env options) in one batch: each row's trajectory and rows (the diverged metric included) as
    run_episode's; a reduced torque limit, which the single agent meets with its torque gain, runs one by one."""
    jobs = _battery_episodes(label, options, reference, speed)
    batched = run_rl_episodes_batched(jobs)
    for episode, (rows, traj) in zip(jobs, batched):
        single_rows, single = run_episode(episode)
        assert _differences(single, traj) == [], episode
        untimed = [r for r in rows if r[5] != "compute_time_per_step_us"]
        assert untimed == [r for r in single_rows if r[5] != "compute_time_per_step_us"]
        assert any(r[5] == "diverged" for r in rows)
