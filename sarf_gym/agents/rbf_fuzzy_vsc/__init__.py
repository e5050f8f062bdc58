"""The paper's controller (Section IV) and what only it uses.

- :mod:`~sarf_gym.agents.rbf_fuzzy_vsc.controller`: :class:`RbfFuzzyVscAgent`, the sliding-mode law whose
  M, C, G, F come from four RBF networks trained online, with the fuzzy switching gain of
  :mod:`sarf_gym.agents.fuzzy`.
- The online learners, both with ``update``, ``predict``, ``predict_batch``, ``n_neurons`` and
  ``last_error``: :class:`GapEkfRBF`, the paper's GAP-EKF RBF network (Section III), and :class:`GapLsRBF`,
  a GAP-grown network whose amplitudes are fitted jointly by least squares. Their sample steps
  (``gap_ekf_step``, ``gap_ls_step``) come as a numpy reference and a numba kernel.
- The training signals: :mod:`~sarf_gym.agents.rbf_fuzzy_vsc.measured_signal` (the torque residual a real
  robot measures), :mod:`~sarf_gym.agents.rbf_fuzzy_vsc.measured_step` (that step compiled whole),
  :mod:`~sarf_gym.agents.rbf_fuzzy_vsc.window` (the sample window) and
  :mod:`~sarf_gym.agents.rbf_fuzzy_vsc.bumpless` (the blend from the nominal model to the networks).
"""

from sarf_gym.agents.rbf_fuzzy_vsc.controller import (
    LEARNERS,
    LS_NETWORK_DEFAULTS,
    MEASURED_NETWORK,
    NETWORK_DEFAULTS,
    PAPER_NETWORK,
    RbfFuzzyVscAgent,
)
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf import GapEkfEvent, GapEkfRBF
from sarf_gym.agents.rbf_fuzzy_vsc.gap_ls import GapLsRBF

__all__ = [
    "RbfFuzzyVscAgent",
    "GapEkfRBF",
    "GapEkfEvent",
    "GapLsRBF",
    "NETWORK_DEFAULTS",
    "PAPER_NETWORK",
    "MEASURED_NETWORK",
    "LS_NETWORK_DEFAULTS",
    "LEARNERS",
]
