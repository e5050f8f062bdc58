"""The one definition of the scalar and per-joint parameter checks (env options, reset options, agents,
the fuzzy gain, wrappers, CLIs).

Each check returns the value as a plain Python ``float``/``int``/``bool`` or raises a ``ValueError`` whose
message names the parameter, the value given and what is allowed::

    positive("dt", 0)        # ValueError: dt must be a finite number > 0, got 0

Numbers are real numbers (Python or numpy ints and floats); ``bool`` is refused where a number is asked
for (``True`` is an ``int`` to Python, never a gain here), and strings are refused everywhere (``"0.5"``
is not silently read as 0.5).
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping

import numpy as np

__all__ = [
    "real",
    "positive",
    "non_negative",
    "finite",
    "integer",
    "flag",
    "choice",
    "three_positive",
    "int_argument",
    "positive_argument",
    "number_argument",
    "distinct",
    "description",
    "three_non_negative",
    "is_real",
    "reals",
]


def is_real(value) -> bool:
    """True for a real number that is not a bool (Python or numpy ints and floats)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def real(
    name: str, value, *, gt: float | None = None, ge: float | None = None, le: float | None = None, what: str | None = None
) -> float:
    """``value`` as a finite float with the bounds given (``gt``: >, ``ge``: >=, ``le``: <=)."""
    bounds = [f"{op} {bound}" for op, bound in ((">", gt), (">=", ge), ("<=", le)) if bound is not None]
    allowed = what or " ".join(["a finite number", " and ".join(bounds)]).strip()
    ok = is_real(value) and math.isfinite(value)
    if ok:
        v = float(value)
        ok = (gt is None or v > gt) and (ge is None or v >= ge) and (le is None or v <= le)
    if not ok:
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return float(value)


def positive(name: str, value) -> float:
    """A finite number > 0."""
    return real(name, value, gt=0)


def non_negative(name: str, value) -> float:
    """A finite number >= 0."""
    return real(name, value, ge=0)


def finite(name: str, value) -> float:
    """Any finite number."""
    return real(name, value)


def integer(name: str, value, minimum: int = 1, maximum: int | None = None, allow_none: bool = False) -> int | None:
    """An integer (Python or numpy, not a bool nor a float) within ``[minimum, maximum]`` (or None if
    ``allow_none``)."""
    if allow_none and value is None:
        return None
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    ok = ok and value >= minimum and (maximum is None or value <= maximum)
    if not ok:
        upper = f" and <= {maximum}" if maximum is not None else ""
        none = "None or " if allow_none else ""
        raise ValueError(f"{name} must be {none}an integer >= {minimum}{upper}, got {value!r}")
    return int(value)


def flag(name: str, value) -> bool:
    """``True`` or ``False`` (numpy bools too; not 0 or 1, not strings)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def choice(name: str, value, allowed):
    """One of ``allowed`` (compared with ==, only for hashable values of the same kind)."""
    allowed = list(allowed)
    try:
        ok = isinstance(value, str) == isinstance(allowed[0], str) and value in allowed
    except TypeError:  # an unhashable value
        ok = False
    if not ok:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def _three(name: str, value, allow_zero: bool) -> tuple[float, float, float]:
    bound = ">= 0" if allow_zero else "> 0"
    message = f"{name} must be a number or 3 finite numbers {bound}, got {value!r}"
    if isinstance(value, (str, bytes)):
        raise ValueError(message)
    try:
        ndim = np.ndim(value)
    except ValueError:  # a ragged sequence
        ndim = -1
    values = (value,) * 3 if ndim == 0 else tuple(value) if ndim == 1 else ()
    if len(values) != 3 or not all(is_real(v) and math.isfinite(v) and (v >= 0 if allow_zero else v > 0) for v in values):
        raise ValueError(message)
    return tuple(float(v) for v in values)


def reals(
    name: str, value, count: int, *, gt: float | None = None, ge: float | None = None, what: str | None = None
) -> tuple[float, ...]:
    """``value`` as ``count`` finite floats with the bounds given (each as in :func:`real`): a sequence or
    array of real numbers, not a string, bytes, a mapping (whose keys would be read) nor a bool among them."""
    bounds = [f"{op} {bound}" for op, bound in ((">", gt), (">=", ge)) if bound is not None]
    allowed = what or f"{count} finite numbers {' and '.join(bounds)}".strip()
    ok = not isinstance(value, (str, bytes, Mapping))
    if ok:
        try:
            ok = np.ndim(value) == 1 and len(value) == count
        except (TypeError, ValueError):  # ragged, or no length
            ok = False
    if ok:
        try:
            values = tuple(real(name, v, gt=gt, ge=ge) for v in value)
        except ValueError:
            ok = False
    if not ok:
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return values


def three_positive(name: str, value) -> tuple[float, float, float]:
    """``value`` as 3 floats > 0 (a single number applies to every joint); a ValueError names ``name``."""
    return _three(name, value, allow_zero=False)


def three_non_negative(name: str, value) -> tuple[float, float, float]:
    """``value`` as 3 floats >= 0 (a single number applies to every joint)."""
    return _three(name, value, allow_zero=True)


def int_argument(minimum: int):
    """An argparse ``type`` for integers >= ``minimum``: a bad value is a usage error naming it."""
    import argparse

    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {value}")
        return value

    convert.__name__ = f"integer >= {minimum}"
    return convert


def positive_argument(text: str) -> float:
    """An argparse ``type`` for finite numbers > 0."""
    import argparse

    try:
        return positive("value", float(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}") from None


def number_argument(*, gt: float | None = None, ge: float | None = None):
    """An argparse ``type`` for finite numbers with these bounds (``gt``: >, ``ge``: >=, as :func:`real`): a bad
    value is a usage error naming it."""
    import argparse

    bounds = " and ".join(f"{op} {bound}" for op, bound in ((">", gt), (">=", ge)) if bound is not None)
    allowed = f"a finite number {bounds}".strip()

    def convert(text: str) -> float:
        try:
            return real("value", float(text), gt=gt, ge=ge)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None

    convert.__name__ = allowed
    return convert


def distinct(option: str, values) -> None:
    """A ValueError ``OPTION names X more than once`` if ``values`` (a CLI's list option) repeats one."""
    values = list(values)
    repeated = sorted({str(v) for v in values if values.count(v) > 1})
    if repeated:
        raise ValueError(f"{option} names {', '.join(repeated)} more than once")


def description(doc: str) -> str:
    """A module docstring's first paragraph as one line of plain text, for ``argparse``'s ``description``: its
    first line alone stops mid-sentence. Inline literals and roles (such as :mod:) keep only their text."""
    paragraph = " ".join(doc.strip().split("\n\n")[0].split())
    return re.sub(r"(?::[\w:]+:)?`{1,2}~?([^`]+)`{1,2}", r"\1", paragraph)
