"""The tracking task on top of the physics: the references q_d(t) (:mod:`~sarf_gym.tasks.references`),
the cost (:mod:`~sarf_gym.tasks.cost`), the tracking-error features of learning agents
(:mod:`~sarf_gym.tasks.features`), the declarative scenarios (:mod:`~sarf_gym.tasks.scenarios`) and the
held-out reference distribution no agent trains on (:mod:`~sarf_gym.tasks.heldout`).
"""

from sarf_gym.tasks.heldout import HELDOUT_KINDS, heldout_reference, heldout_references
from sarf_gym.tasks.references import REFERENCE_FAMILIES, REFERENCES, make_reference
from sarf_gym.tasks.scenarios import SCENARIOS, ScaraRRPConfig, make_config, scenario_names

__all__ = [
    "SCENARIOS",
    "ScaraRRPConfig",
    "make_config",
    "scenario_names",
    "make_reference",
    "REFERENCES",
    "REFERENCE_FAMILIES",
    "HELDOUT_KINDS",
    "heldout_reference",
    "heldout_references",
]
