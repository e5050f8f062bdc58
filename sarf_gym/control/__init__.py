"""Control building blocks: the fuzzy switching gain and the sliding-mode quantities."""

from sarf_gym.control.fuzzy import TABLE_1, FuzzyGain

__all__ = ["FuzzyGain", "TABLE_1"]
