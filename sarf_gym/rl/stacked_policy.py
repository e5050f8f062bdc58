"""The deterministic actions of several trained policies of one architecture for a batch of rows, row i through
policy i, each row with the bits of :func:`~sarf_gym.rl.sb3_agent.deterministic_action` on it alone.

    stacked = StackedPolicies([agent._policy for agent in agents])   # one policy per row, repeats allowed
    actions = stacked(x)                                             # x: (B, in) float32, after normalisation

Which batched form keeps every row's bits was measured on the committed policies (300 real policy inputs
of each label, its five seeds mixed, ``python experiments/scale/stacked_forms.py``): each hidden layer as one
``torch.bmm`` of the rows' 1-row inputs with the stacked weights viewed as ``w.T`` (the layout
``F.linear`` hands BLAS), plus the bias, and the last layer as ``torch.addmv`` row by row. Every row then
equals its own policy's forward (0 % of rows differ, 13 labels, 65 policies). The other forms differ in
87-100 % of the rows of the [64, 64] policies: the last layer as ``bmm`` too (only TD3's [256, 256] kept
its bits), ``baddbmm``, the stacked ``w.T`` as a contiguous copy, ``torch.func.vmap`` over the stacked
weights, and grouping the rows by policy and running each group as one matrix through the policy's own
``F.linear`` (a row in a batch of n does not get the bits it gets alone). ``tests/rl/test_stacked_policy.py``
holds the form on batches of 1 to 40 rows.
"""

from __future__ import annotations

import numpy as np
import torch

from sarf_gym.rl.sb3_agent import mean_action_layers

__all__ = ["StackedPolicies"]


def _layers_of(policies) -> list[list]:
    """Each policy's decision path as functional steps, checked to be plain MLPs of one shape."""
    layers = []
    for i, policy in enumerate(policies):
        steps = None if policy is None else mean_action_layers(policy)
        if steps is None:
            raise ValueError(
                f"policy {i} ({type(policy).__name__}) is not a plain MLP on a vector (SB3's MlpPolicy without "
                "gSDE): it has no stacked form; run its episodes one at a time"
            )
        layers.append(steps)
    shape = _shape(layers[0])
    for i, steps in enumerate(layers):
        if _shape(steps) != shape:
            raise ValueError(f"policy {i} has layers {_shape(steps)}; policy 0 has {shape}: stack one architecture")
    return layers


def _shape(steps) -> tuple:
    return tuple(tuple(s[0].shape) if type(s) is tuple else s.__name__ for s in steps)


def _bounds(policies) -> tuple[bool, np.ndarray, np.ndarray]:
    """``(squash_output, low, high)`` shared by the policies (their action spaces must be one)."""
    first = policies[0]
    low, high = first.action_space.low, first.action_space.high
    for i, policy in enumerate(policies):
        same = np.array_equal(policy.action_space.low, low) and np.array_equal(policy.action_space.high, high)
        if policy.squash_output != first.squash_output or not same:
            raise ValueError(f"policy {i} has another action space or squashing than policy 0")
    return bool(first.squash_output), low, high


class StackedPolicies:
    """Row i of a batch through ``policies[i]`` (SB3 policies whose decision path is a plain MLP of one shape,
    in evaluation mode), in one ``bmm`` a hidden layer: see the module docstring for the form and why."""

    def __init__(self, policies):
        policies = list(policies)
        if not policies:
            raise ValueError("StackedPolicies needs at least one policy")
        layers = _layers_of(policies)
        self.num_rows = len(policies)
        self._policy = policies[0]  # the action space and its unscaling, the same for every row
        self.squash_output, self._low, self._high = _bounds(policies)
        last = max(k for k, step in enumerate(layers[0]) if type(step) is tuple)
        self._steps = []
        with torch.no_grad():
            for k, step in enumerate(layers[0]):
                if type(step) is not tuple:
                    self._steps.append(step)
                    continue
                weights = torch.stack([steps[k][0] for steps in layers])  # (B, out, in), each w as stored
                biases = torch.stack([steps[k][1] for steps in layers])
                if k < last:  # w viewed as w.T, not copied: the strides F.linear gives BLAS (a copy changes bits)
                    self._steps.append(("bmm", weights.transpose(1, 2), biases))
                else:
                    self._steps.append(("addmv", list(weights.unbind(0)), list(biases.unbind(0))))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The policies' outputs (before clipping or unscaling) for float32 inputs ``x`` of shape (B, in)."""
        x = x.float()
        for step in self._steps:
            if type(step) is not tuple:
                x = step(x)
            elif step[0] == "bmm":
                x = torch.bmm(x[:, None, :], step[1])[:, 0] + step[2]
            else:
                x = torch.stack([torch.addmv(b, w, row) for w, b, row in zip(step[1], step[2], x)])
        return x

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        """The deterministic actions (B, action size) for the normalised policy inputs ``observations`` (B, in):
        row i is ``deterministic_action(policies[i], observations[i])``, bit for bit."""
        x = np.ascontiguousarray(observations)
        if x.ndim != 2 or x.shape[0] != self.num_rows:
            raise ValueError(f"observations must have shape ({self.num_rows}, n), got {x.shape}")
        tensor = torch.from_numpy(x) if x.dtype.kind == "f" else torch.as_tensor(x)
        with torch.no_grad():
            actions = self.forward(tensor).numpy().reshape((self.num_rows, *self._low.shape))
        if self.squash_output:
            return self._policy.unscale_action(actions)
        return np.minimum(np.maximum(actions, self._low), self._high)  # np.clip's bits, as deterministic_action
