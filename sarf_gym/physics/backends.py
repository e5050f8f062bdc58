"""The one rule that picks a compute backend, numpy or numba, for every part that has both.

The single and the batched env's step (:mod:`sarf_gym.envs.scara_rrp`, :mod:`sarf_gym.envs.scara_rrp_vector`)
and the learners' sample steps (:mod:`sarf_gym.agents.rbf_fuzzy_vsc.gap_ekf_step`,
:mod:`sarf_gym.agents.rbf_fuzzy_vsc.gap_ls_step`) each come as a numpy reference (for the single env,
the same transcription on Python floats) and a numba-compiled one that tests hold to it. Each takes a
``backend`` keyword and asks :func:`resolve_backend` which of the two to run:

=========  =====================================================================================
"auto"     the default: "numba" when numba imports, else "numpy"
"numba"    the compiled transcription; an ImportError naming the pip command without numba
"numpy"    the reference
=========  =====================================================================================

Every compiled kernel is made by :func:`compiled_kernel`, numba's ``njit(cache=True)`` keyed on the code it
inlines (numba's own cache checks only the kernel's file).
"""

from __future__ import annotations

import hashlib
import sys
import types
from pathlib import Path

import numpy as np

__all__ = [
    "BACKENDS",
    "compiled_kernel",
    "kernel_digest",
    "kernel_functions",
    "kernel_sources",
    "numba_available",
    "resolve_backend",
]

BACKENDS = ("auto", "numba", "numpy")


def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def resolve_backend(backend) -> str:
    """``"numba"`` or ``"numpy"`` for a requested ``backend`` (one of :data:`BACKENDS`), or a ValueError naming
    the value and what is allowed, or an ImportError when ``"numba"`` is asked for without numba."""
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if backend == "numpy":
        return "numpy"
    if numba_available():
        return "numba"
    if backend == "numba":
        raise ImportError("backend='numba' needs numba: pip install numba")
    return "numpy"


def compiled_kernel(function, **options):
    """``numba.njit(cache=True, **options)(function)``, with its on-disk cache keyed on everything it compiles:
    the code of every function of its package that it can reach and the values those read (:func:`kernel_digest`).

    numba's cache is checked against the kernel's own file only ("Cache invalidation fails to recognize
    changes in symbols defined in a different file", numba's notes on caching): a kernel that inlines a
    function of another module would go on running the old code after that function changed, in every
    process that loads it from disk. Here the digest is part of the name numba files the kernel under, so
    any such change compiles it afresh. The digest is of the code in memory, not of the files on disk, so
    that a file edited after its module was imported cannot file the old code under the new source's name
    (old entries stay in ``__pycache__`` until it is cleared, as numba leaves them when a kernel moves line)."""
    import numba

    kernel = types.FunctionType(
        function.__code__, function.__globals__, function.__name__, function.__defaults__, function.__closure__
    )
    kernel.__qualname__ = f"{function.__qualname__}_{kernel_digest(function)[:16]}"
    kernel.__doc__, kernel.__module__, kernel.__kwdefaults__ = function.__doc__, function.__module__, function.__kwdefaults__
    return numba.njit(cache=True, **options)(kernel)


def kernel_digest(function) -> str:
    """SHA-256 of what a compiled ``function`` is made of: for each function of :func:`kernel_functions`, its
    code (bytecode, constants, names, nested code), defaults, and the plain values (numbers, strings, tuples,
    arrays) it reads from its globals and closure, which numba freezes into the kernel."""
    digest = hashlib.sha256()
    for item in kernel_functions(function):
        digest.update(f"{item.__module__}.{item.__qualname__}".encode())
        digest.update(_code_bytes(item.__code__) + _value_bytes(item.__defaults__))
        names = sorted(_names(item.__code__))
        for name in names:
            value = item.__globals__.get(name)
            if isinstance(value, types.ModuleType):
                values = [(f"{name}.{attribute}", getattr(value, attribute)) for attribute in names if hasattr(value, attribute)]
            else:
                values = [(name, value)]
            for label, value in values:
                digest.update(label.encode() + b"=" + _value_bytes(value))
        for cell in item.__closure__ or ():
            digest.update(b"cell=" + _value_bytes(_contents(cell)))
    return digest.hexdigest()


def kernel_sources(function) -> list[Path]:
    """The source files of :func:`kernel_functions`: what a compiled ``function`` inlines, file by file."""
    return sorted({Path(item.__code__.co_filename).resolve() for item in kernel_functions(function)})


def kernel_functions(function) -> list[types.FunctionType]:
    """``function`` and every function it can reach through its globals and closure (a numba kernel's Python
    function, a module's attributes it names), within the top-level package of ``function``'s module, in
    the order of their files and lines."""
    root = Path(sys.modules[function.__module__.partition(".")[0]].__file__).resolve().parent
    found, seen, stack = [], set(), [function]
    while stack:
        item = stack.pop()
        item = getattr(item, "py_func", item)  # a numba dispatcher: the function it compiles
        if not isinstance(item, types.FunctionType) or id(item) in seen:
            continue
        seen.add(id(item))
        if item is not function and root not in Path(item.__code__.co_filename).resolve().parents:
            continue
        found.append(item)
        names = _names(item.__code__)
        for name in names:
            value = item.__globals__.get(name)
            if isinstance(value, types.ModuleType):  # module.function: the attributes it names
                stack += [getattr(value, attribute) for attribute in names if hasattr(value, attribute)]
            elif value is not None:
                stack.append(value)
        stack += [_contents(cell) for cell in item.__closure__ or ()]
    return sorted(found, key=lambda f: (f.__code__.co_filename, f.__code__.co_firstlineno, f.__qualname__))


def _names(code) -> set[str]:
    """The global and attribute names ``code`` and the code nested in it read."""
    names = set(code.co_names)
    for constant in code.co_consts:
        if isinstance(constant, types.CodeType):
            names |= _names(constant)
    return names


def _code_bytes(code) -> bytes:
    parts = [code.co_code, repr((code.co_argcount, code.co_kwonlyargcount, code.co_names, code.co_varnames)).encode()]
    parts += [_code_bytes(c) if isinstance(c, types.CodeType) else _value_bytes(c) for c in code.co_consts]
    return b"\0".join(parts)


def _value_bytes(value) -> bytes:
    """What numba would freeze of a global or constant: plain values by their repr (a frozenset's in sorted
    order, as its repr follows string hashing), arrays by dtype, shape and bytes; anything else (functions,
    classes) by its type's name, since the functions are hashed as code."""
    if value is None or isinstance(value, (bool, int, float, complex, str, bytes, np.generic)):
        return repr(value).encode()
    if isinstance(value, (tuple, list)):
        return b"(" + b",".join(_value_bytes(v) for v in value) + b")"
    if isinstance(value, frozenset):
        return b"{" + b",".join(sorted(_value_bytes(v) for v in value)) + b"}"
    if isinstance(value, np.ndarray):
        return repr((value.dtype.str, value.shape)).encode() + np.ascontiguousarray(value).tobytes()
    return type(value).__qualname__.encode()


def _contents(cell):
    try:
        return cell.cell_contents
    except ValueError:  # a cell not yet assigned
        return None
