"""The records of two act_bits.py runs that differ: python notes/scale/cmp_bits.py A.npz B.npz"""
import sys

import numpy as np

a, b = np.load(sys.argv[1]), np.load(sys.argv[2])
bad = [k for k in a.files if not np.array_equal(a[k], b[k])]
print(len(a.files), "records;", "differ:", bad if bad else "none")
