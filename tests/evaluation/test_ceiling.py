"""The memoryless ceiling's reference law: stiffer holds track better until the sampled loop's margin,
and knowing the disturbance (what memory could buy) removes most of the rest."""

import pytest

from sarf_gym.evaluation.ceiling import ceiling, main


def test_stiffness_buys_precision_and_the_disturbance_is_what_is_left():
    kw = {"horizon": 2.0, "max_episode_steps": 2000}
    plain = ceiling((300.0, 1000.0), damping=(5.0, 12.0), **kw)
    known = ceiling((300.0, 1000.0), damping=(5.0, 12.0), known_disturbance=True, **kw)
    assert plain[1000.0][0] < plain[300.0][0] / 2  # e ~ d / k_p
    assert 5e-3 < plain[300.0][0] < 2e-2 and plain[1000.0][1] == 12.0
    assert known[1000.0][0] < plain[1000.0][0] / 3
    unstable = ceiling((6000.0,), damping=(5.0,), **kw)
    assert unstable[6000.0][0] > 10 * plain[1000.0][0]  # past the held loop's margin
    assert plain[1000.0][2] < 10 < unstable[6000.0][2]  # a stable hold reverses at the reference's extrema


def test_one_frame_of_memory_reads_most_of_the_disturbance():
    """The disturbance read from the held torque and the velocity change over one decision (what a policy
    observing both could compute) buys, at k_p = 1000, a third of the memoryless error, against a sixth for
    the true disturbance; the two options exclude each other."""
    kw = {"horizon": 2.0, "max_episode_steps": 2000}
    plain = ceiling((1000.0,), damping=(12.0, 20.0), **kw)
    read = ceiling((1000.0,), damping=(12.0, 20.0), estimated_disturbance=True, **kw)
    known = ceiling((1000.0,), damping=(12.0, 20.0), known_disturbance=True, **kw)
    assert known[1000.0][0] < read[1000.0][0] < plain[1000.0][0] / 2.5
    from sarf_gym.evaluation.ceiling import HeldFeedback
    from sarf_gym.evaluation.rollout import make_eval_env

    with pytest.raises(ValueError, match="known_disturbance and estimated_disturbance exclude each other"):
        HeldFeedback(make_eval_env("paper-disturbed", 0), 1000.0, known_disturbance=True, estimated_disturbance=True)


def test_a_faster_decision_lets_the_read_disturbance_buy_more():
    """The decision rate bounds what one frame of memory buys: held 5 ms instead of 10, the same stiff law
    with the disturbance read from one frame tracks at least twice as well (measured: 3.4e-4 at 10 ms,
    1.7e-4 at 5 ms for k_p = 2500)."""
    kw = {"horizon": 2.0, "max_episode_steps": 2000, "damping": (30.0,), "estimated_disturbance": True}
    slow = ceiling((2500.0,), hold=10, **kw)
    fast = ceiling((2500.0,), hold=5, **kw)
    assert fast[2500.0][0] < slow[2500.0][0] / 1.8


@pytest.mark.integration
def test_the_cli_measures_the_scenario_it_is_given(capsys):
    assert main(["--gains", "300", "--scenario", "chirp"]) == 0
    out = capsys.readouterr().out
    assert "chirp, reference start, torque held 10 ms" in out
    figure = float(out.splitlines()[-1].split()[1])
    assert figure == pytest.approx(ceiling((300.0,), scenario="chirp")[300.0][0], rel=1e-3)  # printed to 4 digits
    with pytest.raises(SystemExit):
        main(["--scenario", "nope"])
    with pytest.raises(SystemExit):
        main(["--hold", "0"])
