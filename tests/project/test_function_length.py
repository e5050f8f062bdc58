"""Functions stay under about 60 lines unless they are a compiled hot path that says why it is kept whole.

A function's length is that of its body after the docstring: ``ruff format`` puts each parameter of a long
signature on a line of its own, which says nothing of how much the function does."""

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


def _first_statement(node: ast.FunctionDef) -> ast.stmt:
    """The body's first statement after the docstring (the docstring itself if it is all there is)."""
    body = node.body
    has_docstring = isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
    return body[1] if has_docstring and len(body) > 1 else body[0]


def long_functions() -> set[tuple[str, str, int]]:
    found = set()
    for folder in ("sarf_gym", "baselines", "agents", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if "models" in path.relative_to(ROOT).parts:
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    length = node.end_lineno - _first_statement(node).lineno + 1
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
