"""What a benchmark run writes besides its metrics: the figures (:mod:`~sarf_gym.reporting.figures`), the
arm's animation, the learning curves, the learning-gain table and the report that writes ``results/`` as
one set (:mod:`~sarf_gym.reporting.report`). Nothing here writes outside the run's output directory.
"""
