"""Online learners: the GAP-EKF RBF network of the paper's Section III."""

from sarf_gym.learning.gap_ekf import GapEkfEvent, GapEkfRBF

__all__ = ["GapEkfRBF", "GapEkfEvent"]
