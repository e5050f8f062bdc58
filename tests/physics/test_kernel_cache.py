"""The compiled kernels' on-disk cache follows every source they inline (sarf_gym.physics.backends.compiled_kernel)."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("numba")

from sarf_gym.physics.backends import compiled_kernel, kernel_digest, kernel_sources  # noqa: E402

pytestmark = pytest.mark.integration

PACKAGE = Path(__file__).resolve().parents[2] / "sarf_gym"

CALLEE = """
from numba.extending import register_jitable

OFFSET = {offset}


@register_jitable
def shifted(x):
    return x + OFFSET
"""

KERNELS = """
import numba

from sarf_gym.physics.backends import compiled_kernel
from kernelpkg import callee


def doubled(x):
    return callee.shifted(x) * 2.0


def tripler():
    from kernelpkg.callee import shifted

    def tripled(x):  # reaches the callee through its closure
        return shifted(x) * 3.0
    return tripled


kernel = compiled_kernel(doubled)
closure = compiled_kernel(tripler())
plain = numba.njit(cache=True)(doubled)  # numba's own cache: its file only
"""

RUN = (
    "from kernelpkg.kernels import closure, kernel, plain; "
    "print(kernel(1.0), closure(1.0), plain(1.0), kernel.stats.cache_hits[kernel.signatures[0]] > 0)"
)


#: the callee imported, then its file edited, then the kernel made: the process compiles the code it holds
EDITED_AFTER_IMPORT = """
import pathlib
import kernelpkg.callee as callee
path = pathlib.Path(callee.__file__)
path.write_text(path.read_text().replace("OFFSET = 1.0", "OFFSET = 100.0"))
from kernelpkg.kernels import kernel
print(kernel(1.0))
"""


def _run(root: Path, code: str = RUN, **env) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True, env={**os.environ, **env}
    )
    return out.stdout.split()


def _package(root: Path) -> Path:
    package = root / "kernelpkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "kernels.py").write_text(textwrap.dedent(KERNELS))
    (package / "callee.py").write_text(CALLEE.format(offset=1.0))
    return package


def test_a_change_in_an_inlined_module_compiles_the_kernel_afresh(tmp_path):
    package = _package(tmp_path)
    assert _run(tmp_path) == ["4.0", "6.0", "4.0", "False"]  # compiled, and written to __pycache__
    assert _run(tmp_path) == ["4.0", "6.0", "4.0", "True"]  # loaded from disk
    (package / "callee.py").write_text(CALLEE.format(offset=100.0))
    kernel, closure, plain, loaded = _run(tmp_path)
    assert (kernel, closure, loaded) == ("202.0", "303.0", "False")
    # the hazard the helper exists for: numba's own cache still runs the old callee (if a numba release
    # tracks other files, this fails, and compiled_kernel may go back to numba.njit(cache=True))
    assert plain == "4.0"


def test_a_file_edited_after_its_import_does_not_key_the_old_code(tmp_path):
    _package(tmp_path)
    assert _run(tmp_path, EDITED_AFTER_IMPORT) == ["4.0"]  # the old callee, as this process holds it
    kernel, closure, plain, loaded = _run(tmp_path)  # the new callee on disk and in memory
    assert (kernel, closure, loaded) == ("202.0", "303.0", "False")


def test_the_digest_is_the_same_in_every_process():
    code = (
        "from sarf_gym.agents.rbf_fuzzy_vsc import measured_step; from sarf_gym.physics.backends import kernel_digest; "
        "print(kernel_digest(measured_step.learn.py_func))"
    )
    digests = {_run(Path.cwd(), code, PYTHONHASHSEED=str(seed))[0] for seed in (0, 1, 2)}
    assert len(digests) == 1  # else every process would compile the kernel anew


def test_the_digest_follows_code_and_frozen_values_not_lines():
    def make(offset, body):
        namespace = {"__name__": __name__, "OFFSET": offset}
        exec(compile("\n" * body + "def shifted(x):\n    return x + OFFSET\n", __file__, "exec"), namespace)
        return namespace["shifted"]

    assert kernel_digest(make(1.0, 0)) == kernel_digest(make(1.0, 5))  # moved down five lines
    assert kernel_digest(make(1.0, 0)) != kernel_digest(make(2.0, 0))  # a global numba freezes


def test_the_measured_step_is_keyed_on_the_modules_it_inlines():
    from sarf_gym.agents.rbf_fuzzy_vsc import measured_step

    names = {path.relative_to(PACKAGE).as_posix() for path in kernel_sources(measured_step.learn.py_func)}
    assert names == {
        "agents/rbf_fuzzy_vsc/measured_step.py",
        "agents/rbf_fuzzy_vsc/measured_signal.py",
        "agents/rbf_fuzzy_vsc/gap_ekf_step.py",
    }


def test_kernel_sources_stay_within_the_top_level_package():
    from sarf_gym.physics.integrator import rk4_substep

    def stepped(x):  # this test module is its own top-level package: sarf_gym is outside it
        return rk4_substep(x)

    assert kernel_sources(stepped) == [Path(__file__).resolve()]


def test_a_kernel_keeps_its_name_in_the_cache_and_its_behaviour():
    def halved(x, y=4.0):
        return x / y

    kernel = compiled_kernel(halved, error_model="numpy")
    assert kernel.py_func.__qualname__.startswith(halved.__qualname__ + "_")
    assert kernel(2.0) == 0.5 and kernel(1.0, 0.0) == float("inf")  # numpy's error model: no ZeroDivisionError
    assert halved.__qualname__.endswith("halved")  # the function itself is not renamed


def test_every_cached_kernel_goes_through_compiled_kernel():
    offenders = [
        str(path.relative_to(PACKAGE))
        for path in sorted(PACKAGE.rglob("*.py"))
        if path.name != "backends.py" and "cache=True" in path.read_text()
    ]
    assert offenders == []
