"""Whether numba's ``np.dot`` rounds a small matrix-vector product as numpy's ``@`` does (both go through an
OpenBLAS ``dgemv``: numpy's own copy, numba's through scipy's), against a plain loop of float sums.

    python experiments/scale/blas_dot.py [--samples 100000]

The measured base's glue (``RbfFuzzyVscAgent._learn_measured``) multiplies 3x4, 3x3 and 3x1 output maps by
3- and 4-vectors with ``@``; compiled with numba's ``np.dot`` it would keep its bits where a loop would not.
"""

import argparse

import numba
import numpy as np


@numba.njit
def dot_numba(a, x):
    return np.dot(a, x)


@numba.njit
def dot_loop(a, x):
    y = np.zeros(a.shape[0])
    for i in range(a.shape[0]):
        s = 0.0
        for j in range(a.shape[1]):
            s += a[i, j] * x[j]
        y[i] = s
    return y


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100000)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    for shape in ((3, 4), (3, 3), (3, 1)):
        numba_differs = loop_differs = 0
        for _ in range(args.samples):
            a, x = rng.standard_normal(shape), rng.standard_normal(shape[1])
            y = a @ x
            numba_differs += not np.array_equal(y, dot_numba(a, x))
            loop_differs += not np.array_equal(y, dot_loop(a, x))
        print(
            f"{shape[0]}x{shape[1]} @ {shape[1]}: {args.samples} random products, numba np.dot differs from numpy's @ "
            f"in {numba_differs}, a loop of float sums in {loop_differs}"
        )


if __name__ == "__main__":
    main()
