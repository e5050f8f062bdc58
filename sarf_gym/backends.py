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
"""

from __future__ import annotations

__all__ = ["BACKENDS", "numba_available", "resolve_backend"]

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
