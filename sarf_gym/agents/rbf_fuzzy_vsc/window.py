"""A fixed-size window of the most recent (input, target) samples: bounded memory for long runs."""

from __future__ import annotations

import numpy as np

__all__ = ["SampleWindow"]


class SampleWindow:
    """Ring buffer of the last ``capacity`` samples ``(x, y)``; :meth:`arrays` returns them oldest first."""

    def __init__(self, capacity: int, n_inputs: int, n_outputs: int):
        if isinstance(capacity, bool) or not isinstance(capacity, (int, np.integer)) or capacity < 1:
            raise ValueError(f"capacity must be an integer >= 1, got {capacity!r}")
        self.capacity = int(capacity)
        self._x = np.empty((self.capacity, n_inputs))
        self._y = np.empty((self.capacity, n_outputs))
        self._slot = 0
        self.n_seen = 0

    def __len__(self) -> int:
        return min(self.n_seen, self.capacity)

    def append(self, x, y) -> None:
        slot = self._slot
        self._x[slot] = x
        self._y[slot] = y
        self._slot = slot + 1 if slot + 1 < self.capacity else 0
        self.n_seen += 1

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the kept inputs and targets, oldest first: shapes ``(len, n_inputs)``, ``(len, n_outputs)``."""
        if self.n_seen <= self.capacity:
            return self._x[: self.n_seen].copy(), self._y[: self.n_seen].copy()
        order = np.r_[self._slot : self.capacity, 0 : self._slot]
        return self._x[order], self._y[order]
