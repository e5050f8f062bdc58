"""A restricted reader for the Python expressions that rl-baselines3-zoo's YAML files hold as strings.

The zoo runs ``eval`` on ``policy_kwargs`` and ``normalize`` and imports whatever dotted name ``env_wrapper``
and ``callback`` give, so a hyperparameter file from elsewhere can run code. Here nothing in a YAML is
executed or imported unless it is on a list:

- :func:`literal` reads an expression made of literals (numbers, strings, ``True``/``False``/``None``),
  lists, tuples, dicts, ``dict(key=value, ...)``, a sign before a number, and the names of
  :data:`ALLOWED_NAMES` (activation functions and optimisers, written as the zoo writes them:
  ``nn.ReLU``, ``RMSpropTFLike``). Anything else (a call, an attribute, a subscript, a lambda, a
  comprehension, an operator) is refused with the expression and what is allowed, and nothing of it runs:
  the text is parsed (:mod:`ast`), never evaluated.
- :func:`wrapper_class` imports an ``env_wrapper`` class only if its dotted name is in
  :data:`ALLOWED_WRAPPERS`.
- A ``callback`` entry is refused: the training adds its own callbacks and runs none that a file names.

Every string in the ``policy_kwargs`` and ``normalize`` entries of this project's files and of rl-zoo's
``hyperparams/*.yml`` reads (``tests/rl/test_zoo_yaml.py``).
"""

from __future__ import annotations

import ast
import importlib
from typing import Any

__all__ = ["ALLOWED_NAMES", "ALLOWED_WRAPPERS", "literal", "wrapper_class", "check_no_callback"]

#: The names an expression may use, and the (module, attribute) each stands for. ``nn`` is torch.nn as the
#: zoo has it in scope; ``th.nn`` and ``torch.nn`` spell the same.
ALLOWED_NAMES: dict[str, tuple[str, str]] = {
    **{
        f"{prefix}{name}": ("torch.nn", name)
        for prefix in ("nn.", "th.nn.", "torch.nn.")
        for name in ("ReLU", "Tanh", "ELU", "GELU", "LeakyReLU", "SiLU", "Sigmoid", "Softplus", "Identity")
    },
    **{
        f"{prefix}{name}": ("torch.optim", name)
        for prefix in ("th.optim.", "torch.optim.")
        for name in ("Adam", "AdamW", "RMSprop", "SGD")
    },
    "RMSpropTFLike": ("stable_baselines3.common.sb2_compat.rmsprop_tf_like", "RMSpropTFLike"),
}

#: The wrappers a YAML's ``env_wrapper`` may name: this project's (also under their 0.1 paths, which warn),
#: and Gymnasium's and sb3-contrib's that fit a continuous-control env.
ALLOWED_WRAPPERS = frozenset(
    {
        "sarf_gym.rl.wrappers.ActionRepeat",
        "sarf_gym.rl.wrappers.ResidualAction",
        "sarf_gym.wrappers.ActionRepeat",
        "sarf_gym.wrappers.ResidualAction",
        "gymnasium.wrappers.TimeLimit",
        "gymnasium.wrappers.time_limit.TimeLimit",
        "gymnasium.wrappers.ClipAction",
        "gymnasium.wrappers.RescaleAction",
        "gymnasium.wrappers.TimeAwareObservation",
        "sb3_contrib.common.wrappers.TimeFeatureWrapper",
    }
)

_CONSTANTS = (int, float, str, bool, type(None))


def literal(text: str, key: str) -> Any:
    """The value of the expression ``text`` (the YAML entry ``key``), read without running any of it."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"{key}: {text!r} is not an expression ({exc.msg})") from None
    return _value(tree.body, key, text)


def _refuse(node: ast.AST, key: str, text: str):
    raise ValueError(
        f"{key}: {ast.unparse(node)!r} in {text!r} is not allowed (a YAML's expressions are read, not run); allowed: "
        f"numbers, strings, True/False/None, lists, tuples, dicts, dict(key=value, ...) and the names "
        f"{sorted(ALLOWED_NAMES)}"
    )


def _value(node: ast.AST, key: str, text: str) -> Any:  # noqa: C901  (one case per allowed node kind)
    if isinstance(node, ast.Constant) and isinstance(node.value, _CONSTANTS):
        return node.value
    if (
        isinstance(node, ast.UnaryOp)
        and isinstance(node.op, (ast.USub, ast.UAdd))
        and isinstance(node.operand, ast.Constant)
        and type(node.operand.value) in (int, float)
    ):
        return -node.operand.value if isinstance(node.op, ast.USub) else node.operand.value
    if isinstance(node, ast.List):
        return [_value(item, key, text) for item in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_value(item, key, text) for item in node.elts)
    if isinstance(node, ast.Dict) and None not in node.keys:
        return {_value(k, key, text): _value(v, key, text) for k, v in zip(node.keys, node.values)}
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "dict"
        and not node.args
        and all(kw.arg is not None for kw in node.keywords)
    ):
        return {kw.arg: _value(kw.value, key, text) for kw in node.keywords}
    if isinstance(node, (ast.Name, ast.Attribute)) and ast.unparse(node) in ALLOWED_NAMES:
        module, attribute = ALLOWED_NAMES[ast.unparse(node)]
        return getattr(importlib.import_module(module), attribute)
    _refuse(node, key, text)


def wrapper_class(name: str):
    """The ``env_wrapper`` class named ``name``, if it is in :data:`ALLOWED_WRAPPERS` (else nothing is
    imported)."""
    if not isinstance(name, str) or name not in ALLOWED_WRAPPERS:
        raise ValueError(
            f"env_wrapper: {name!r} is not an allowed wrapper (a YAML's names are imported only "
            f"from a list); allowed: {sorted(ALLOWED_WRAPPERS)}"
        )
    module, cls = name.rsplit(".", 1)
    return getattr(importlib.import_module(module), cls)


def check_no_callback(hp: dict) -> None:
    """Refuse a ``callback`` entry: the training runs its own callbacks, none that a file names."""
    if "callback" in hp:
        raise ValueError(
            f"callback: {hp['callback']!r} is not run (a YAML's names are not imported); the "
            "training adds its own callbacks (the evaluation, checkpoints, log_std_ceiling)"
        )
