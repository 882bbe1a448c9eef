"""Settings of every test session: the tests in tests/ and the doctests in src/casteljau."""

import os

# The tests compare the compiled kernels with the NumPy path: the kernels compile on their
# first call in the test process (CASTELJAU_NUMBA=1), not in a background compiler that
# would compete with the tests for the cores.  A setting given by the caller is kept.
os.environ.setdefault("CASTELJAU_NUMBA", "1")
