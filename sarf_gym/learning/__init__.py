"""Online learners: the paper's GAP-EKF RBF network (Section III) and a GAP-grown RBF network whose
amplitudes are fitted jointly by least squares. Both offer ``update``, ``predict``, ``predict_batch``,
``n_neurons`` and ``last_error``."""

from sarf_gym.learning.gap_ekf import GapEkfEvent, GapEkfRBF
from sarf_gym.learning.gap_ls import GapLsRBF

__all__ = ["GapEkfRBF", "GapEkfEvent", "GapLsRBF"]
