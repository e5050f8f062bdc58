"""The one rule that picks a compute backend, numpy or numba, for every part that has both.

The single and the batched env's step (:mod:`sarf_gym.envs.scara_rrp`, :mod:`sarf_gym.envs.scara_rrp_vector`)
and the learners' sample steps (:mod:`sarf_gym.learning.gap_ekf_step`, :mod:`sarf_gym.learning.gap_ls_step`)
each come as a numpy reference (for the single env, the same transcription on Python floats) and a
numba-compiled one that tests hold to it. Each takes a ``backend`` keyword and asks :func:`resolve_backend`
which of the two to run:

=========  =====================================================================================
"auto"     the default: "numba" when numba imports, else "numpy"
"numba"    the compiled transcription; an ImportError naming the pip command without numba
"numpy"    the reference
=========  =====================================================================================

Every compiled kernel is made by :func:`compiled_kernel`, numba's ``njit(cache=True)`` keyed on the sources
it inlines (numba's own cache checks only the kernel's file).
"""

from __future__ import annotations

import hashlib
import sys
import types
from pathlib import Path

__all__ = ["BACKENDS", "compiled_kernel", "kernel_sources", "numba_available", "resolve_backend"]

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
    """``numba.njit(cache=True, **options)(function)``, with its on-disk cache keyed on every source file of its
    package that it can reach (:func:`kernel_sources`).

    numba's cache is checked against the kernel's own file only ("Cache invalidation fails to recognize
    changes in symbols defined in a different file", numba's notes on caching): a kernel that inlines a
    function of another module would go on running the old code after that function changed, in every
    process that loads it from disk. Here the digest of the reachable sources is part of the name numba
    files the kernel under, so any such change compiles it afresh (old entries stay in ``__pycache__``
    until it is cleared, as numba leaves them when a kernel moves line)."""
    import numba

    digest = hashlib.sha256()
    for path in kernel_sources(function):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    kernel = types.FunctionType(function.__code__, function.__globals__, function.__name__, function.__defaults__,
                                function.__closure__)
    kernel.__qualname__ = f"{function.__qualname__}_{digest.hexdigest()[:16]}"
    kernel.__doc__, kernel.__module__, kernel.__kwdefaults__ = function.__doc__, function.__module__, function.__kwdefaults__
    return numba.njit(cache=True, **options)(kernel)


def kernel_sources(function) -> list[Path]:
    """The source files of ``function`` and of every function it can reach through its globals and closure
    (a numba kernel's Python function, a module's attributes it names), within the top-level package of
    ``function``'s module: what a compiled ``function`` inlines."""
    root = Path(sys.modules[function.__module__.partition(".")[0]].__file__).resolve().parent
    files, seen, stack = set(), set(), [function]
    while stack:
        item = stack.pop()
        item = getattr(item, "py_func", item)  # a numba dispatcher: the function it compiles
        if not isinstance(item, types.FunctionType) or id(item) in seen:
            continue
        seen.add(id(item))
        path = Path(item.__code__.co_filename).resolve()
        if root not in path.parents:
            continue
        files.add(path)
        names = _names(item.__code__)
        for name in names:
            value = item.__globals__.get(name)
            if isinstance(value, types.ModuleType):  # module.function: the attributes it names
                stack += [getattr(value, attribute) for attribute in names if hasattr(value, attribute)]
            elif value is not None:
                stack.append(value)
        stack += [_contents(cell) for cell in item.__closure__ or ()]
    return sorted(files)


def _names(code) -> set[str]:
    """The global and attribute names ``code`` and the code nested in it read."""
    names = set(code.co_names)
    for constant in code.co_consts:
        if isinstance(constant, types.CodeType):
            names |= _names(constant)
    return names


def _contents(cell):
    try:
        return cell.cell_contents
    except ValueError:  # a cell not yet assigned
        return None
