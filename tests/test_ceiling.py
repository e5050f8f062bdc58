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


def test_the_cli_measures_the_scenario_it_is_given(capsys):
    assert main(["--gains", "300", "--scenario", "chirp"]) == 0
    out = capsys.readouterr().out
    assert "chirp, reference start" in out
    figure = float(out.splitlines()[-1].split()[1])
    assert figure == pytest.approx(ceiling((300.0,), scenario="chirp")[300.0][0], rel=1e-3)  # printed to 4 digits
    with pytest.raises(SystemExit):
        main(["--scenario", "nope"])
