"""Functions stay under about 60 lines unless they are a compiled hot path that says why it is kept whole."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LIMIT = 60
#: (file, function): kept whole, each with a comment above it giving the reason
COMPILED = {
    ("sarf_gym/agents/rbf_fuzzy_vsc/gap_ekf_step.py", "_step_loops"),  # numba kernel, a transcription of step_numpy
    ("sarf_gym/agents/rbf_fuzzy_vsc/gap_ekf_step.py", "_bias_step_loops"),  # numba kernel, its solve written out
    ("sarf_gym/agents/rbf_fuzzy_vsc/gap_ls_step.py", "_step_loops"),  # numba kernel, a transcription of step_numpy
    ("sarf_gym/physics/integrator.py", "rk4_substep"),  # the single env's hot path on floats, and numba's
    ("sarf_gym/agents/rbf_fuzzy_vsc/measured_step.py", "learn"),  # numba: the measured learning step in one call
}


def long_functions() -> set[tuple[str, str, int]]:
    found = set()
    for folder in ("sarf_gym", "baselines", "agents", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if "models" in path.relative_to(ROOT).parts:
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    length = node.end_lineno - node.lineno + 1
                    if length > LIMIT:
                        found.add((str(path.relative_to(ROOT)), node.name, length))
    return found


def test_no_function_is_over_the_limit_but_the_compiled_kernels():
    assert {(path, name, n) for path, name, n in long_functions() if (path, name) not in COMPILED} == set()


def test_each_kernel_kept_whole_says_why():
    for path, name in COMPILED:
        lines = (ROOT / path).read_text().splitlines()
        at = next(i for i, line in enumerate(lines) if line.startswith(f"def {name}("))
        assert lines[at - 1].startswith("#") and "whole" in lines[at - 2] + lines[at - 1], (path, name)
