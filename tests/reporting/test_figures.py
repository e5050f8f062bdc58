"""The figures and the arm animation: built from real runs, readable axes, the same bytes twice."""

import io

import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.reporting import report
from sarf_gym.reporting.figures import distinct_styles, error_comparison_figure, summary_figure, torque_small_multiples


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name in ("smc-sat", "pd"):
        env = make_eval_env("paper-disturbed", 0, "reference", horizon=0.3)
        out[name] = rollout(env, agents.make(name, env), 0)
    return out


def test_the_error_figure_splits_classical_from_rl_on_a_log_axis_that_starts_near_the_data(runs):
    fig = error_comparison_figure({"classical": {"smc-sat": runs["smc-sat"]}, "RL": {"pd": runs["pd"]}}, "t")
    axes = fig.get_axes()
    assert len(axes) == 6 and all(ax.get_yscale() == "log" for ax in axes)
    assert [ax.get_title() for ax in axes[:2]] == ["classical agents", "RL agents"]
    smallest = np.abs(runs["smc-sat"].q - runs["smc-sat"].q_des)[runs["smc-sat"].t >= 0.1].min()
    assert axes[0].get_ylim()[0] > 1e-3 * smallest  # not pulled down to the exact zero at t = 0


def _bands(ax):
    """The torque lines of one column (not the bands' separators), top band first."""
    return [line for line in ax.get_lines() if len(line.get_xdata()) > 2]


def test_the_torques_are_bands_with_one_scale_per_joint(runs):
    """One band per agent, all of one height down a column, each holding its agent's whole torque, and
    its tick labels reading that band's own torque."""
    from sarf_gym.reporting.figures import BAND_PITCH

    fig = torque_small_multiples(runs, "t")
    axes = fig.get_axes()
    assert len(axes) == 3
    for j, ax in enumerate(axes):
        torques = [traj.torque[:, j] for traj in runs.values()]
        top = ax.get_ylim()[1]
        low = top - (ax.get_ylim()[1] - ax.get_ylim()[0]) / (1 + (len(runs) - 1) * BAND_PITCH)
        pitch = (top - low) * BAND_PITCH
        assert low <= min(t.min() for t in torques) and max(t.max() for t in torques) <= top
        for row, (line, torque) in enumerate(zip(_bands(ax), torques, strict=True)):
            np.testing.assert_allclose(line.get_ydata(), torque - row * pitch, rtol=0, atol=1e-9 * pitch)
        ticks = ax.yaxis.get_major_locator()()
        labels = [float(text.get_text()) for text in ax.get_yticklabels()]
        rows = np.floor((top - np.asarray(ticks)) / pitch)
        np.testing.assert_allclose(np.asarray(ticks) + rows * pitch, labels, atol=1e-9 * pitch)


def test_the_torque_figure_shows_every_name_whole(runs):
    """The left margin grows with the longest name, which stays clear of the tick labels: a residual's
    name was cut at the figure's edge."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Annotation

    long_names = {"ppo-residual-rbf-fuzzy-vsc-measured": runs["pd"], "pd": runs["pd"]}
    for group in (runs, long_names):
        fig = torque_small_multiples(group, "t")
        canvas = FigureCanvasAgg(fig)
        canvas.draw()  # as savefig draws it: the labels' extents in pixels
        renderer = canvas.get_renderer()
        first = fig.get_axes()[0]
        names = [t for t in first.texts if isinstance(t, Annotation)]
        assert [t.get_text() for t in names] == list(group)
        ticks = min(label.get_window_extent(renderer).x0 for label in first.get_yticklabels() if label.get_text())
        for name in names:
            extent = name.get_window_extent(renderer)
            assert extent.x0 >= 0.05 * fig.dpi and extent.x1 < ticks, name.get_text()
        widths = [ax.get_position().width * fig.get_figwidth() for ax in fig.get_axes()]
        assert widths == pytest.approx([widths[0]] * 3)


def test_the_summary_figure_draws_one_dot_per_agent_and_scenario_and_intervals_for_trained_seeds():
    scores = {("a", "s1"): (1e-3, 1e-3, 1e-3), ("b", "s1"): (1e-2, 5e-3, 2e-2), ("a", "s2"): (np.nan,) * 3}
    fig = summary_figure(scores, ["a", "b"], ["s1", "s2"], "t")
    assert [ax.get_xscale() for ax in fig.get_axes()] == ["log", "log"]
    assert [t.get_text() for t in fig.get_axes()[0].get_yticklabels()] == ["a", "b"]
    fig.savefig(io.BytesIO(), format="png")


def test_the_arm_animation_is_a_gif_of_both_runs_and_the_same_bytes_twice(runs):
    pytest.importorskip("pygame")
    iio = pytest.importorskip("imageio.v3")
    from sarf_gym.reporting.animation import arm_animation

    data = arm_animation(runs, fps=20)
    assert data[:6] == b"GIF89a" and data == arm_animation(runs, fps=20)
    frames = iio.imread(data, extension=".gif", index=None)
    assert frames.shape[0] == len(range(0, len(runs["pd"].t), 50)) and frames.shape[2] == 2 * 340


def test_a_label_of_two_lines_gets_a_caption_line_more(runs):
    pytest.importorskip("pygame")
    iio = pytest.importorskip("imageio.v3")
    from sarf_gym.reporting.animation import LINE_HEIGHT, arm_animation

    one = iio.imread(arm_animation(runs, fps=20), extension=".gif", index=None)
    two = iio.imread(arm_animation({f"{k}\n(a case)": v for k, v in runs.items()}, fps=20), extension=".gif", index=None)
    assert two.shape[1] == one.shape[1] + LINE_HEIGHT and two.shape[2] == one.shape[2]


def test_the_best_rl_agent_is_the_one_with_the_lowest_mean_error():
    rows = [
        (a, "paper-disturbed", st, 0, j, "rms_error_after_1s", v * j, ts)
        for a, v, ts in (("x", 1e-2, "0"), ("x", 3e-2, "1"), ("y", 1.5e-2, "0"))
        for st in ("reference", "rest")
        for j in (1, 2, 3)
    ]
    assert report.best_rl_agent(rows, ["x", "y"]) == "y" and report.best_rl_agent(rows, []) is None


def test_a_label_without_runs_of_the_scenario_is_no_candidate_and_no_warning():
    import warnings

    rows = [("x", "chirp", "reference", 0, j, "rms_error_after_1s", 1e-2, "0") for j in (1, 2, 3)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "Mean of empty slice" was raised for such a label
        assert report.best_rl_agent(rows, ["x"]) is None and report.best_rl_agent(rows, ["x"], "chirp") == "x"


def test_the_animation_shows_a_pure_rl_label_not_a_residual():
    from pathlib import Path

    from sarf_gym.evaluation.cli import pure_rl_labels
    from sarf_gym.rl.sb3_agent import find_saved_agents

    saved = find_saved_agents(Path(__file__).parents[2] / "agents" / "models")
    pure = pure_rl_labels(saved)
    residuals = [name for name in saved if name.startswith("ppo-residual-")]
    assert residuals and pure and not set(pure) & set(residuals)
    assert set(pure) | set(residuals) == set(saved)


def test_the_agents_of_one_panel_have_colours_of_their_own():
    """A panel shows a run's classical agents or its RL labels (13 each in the default run): no two of one
    group share a colour, whatever their line styles (tab10's ten gave three RL pairs one colour)."""
    from matplotlib.colors import to_rgb

    from sarf_gym.evaluation.benchmark import CLASSICAL_AGENTS

    rl = [f"rl-label-{k:02d}" for k in range(13)]
    styles = distinct_styles(list(CLASSICAL_AGENTS) + rl)
    for group in (list(CLASSICAL_AGENTS), rl):
        colours = [to_rgb(styles[name][0]) for name in group]
        assert len(group) == 13 and len(set(colours)) == len(colours)
    assert len(set(styles.values())) == len(styles)


def test_an_agent_looks_the_same_in_every_figure_of_a_run_and_no_two_alike(runs):
    from matplotlib.colors import to_rgb

    from sarf_gym.evaluation.rl_statistics import performance_profile_figure
    from sarf_gym.reporting.learning_curves import learning_curve_figure

    run_agents = ["pd", "smc-sat"] + [f"ppo-{k:02d}" for k in range(12)]
    styles = distinct_styles(run_agents)
    assert len(set(styles.values())) == len(run_agents)
    error = error_comparison_figure({"classical": {"smc-sat": runs["smc-sat"]}, "RL": {"pd": runs["pd"]}}, "t", styles)
    errors = np.array([1e-3, 1e-2])
    profiles = {"ppo-11": np.array([0.5, 1.0]), "pd": np.array([0.0, 1.0])}
    profile = performance_profile_figure(errors, profiles, {k: (p, p) for k, p in profiles.items()}, styles=styles)
    seed = {"agent_steps": np.array([1.0, 2.0]), "wall_time_s": np.array([1.0, 2.0]), "error": np.array([1e-2, 1e-3])}
    curves = learning_curve_figure(
        {"ppo-11": {("chirp", "reference"): [seed]}, "ppo-03": {("chirp", "reference"): [seed]}}, "agent_steps", styles
    )
    looks = {}
    for fig in (error, profile, curves):
        for ax in fig.get_axes():
            for line in ax.get_lines():
                name = line.get_label().split(" (")[0]  # the learning curves add "(n seeds)"
                looks.setdefault(name, set()).add((to_rgb(line.get_color()), line.get_linestyle()))
    assert set(looks) == {"pd", "smc-sat", "ppo-11", "ppo-03"}
    for name, seen in looks.items():
        colour, style = styles[name]
        assert seen == {(to_rgb(colour), style)}, name
    # without the run's styles the error figure restarts its colours in each column: pd would look like smc-sat
    alone = error_comparison_figure({"classical": {"smc-sat": runs["smc-sat"]}, "RL": {"pd": runs["pd"]}}, "t")
    first = [ax.get_lines()[0].get_color() for ax in alone.get_axes()[:2]]
    assert first[0] == first[1]
