"""The physics of the RRP SCARA arm, with no notion of a task: the plant's terms M, C, G, F and the
disturbance (:mod:`~sarf_gym.physics.plant`), the RK4 step of its equation of motion
(:mod:`~sarf_gym.physics.integrator`) and the rule that picks the numpy reference or the numba kernel
of every part that has both (:mod:`~sarf_gym.physics.backends`).
"""

from sarf_gym.physics.plant import PAPER_PLANT, ScaraPlant

__all__ = ["ScaraPlant", "PAPER_PLANT"]
