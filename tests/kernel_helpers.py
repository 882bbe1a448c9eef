"""What the compiled-kernel tests share."""

import os
import subprocess
import sys

import numpy as np
import pytest


def printed_without_numba(code: str) -> list[str]:
    """The words ``code`` prints in a fresh interpreter with ``CASTELJAU_NUMBA=0``."""
    env = {**os.environ, "CASTELJAU_NUMBA": "0"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def assert_agree(fused, generic, weight):
    """Value to 1e-13 and gradients to 1e-12 relative, above the rounding of the residuals.

    Each residual is known to ~ε absolute either way (the two paths compute the midpoint by
    different formulas), so where the residuals are tiny (as for constant points, where
    they are rounding alone) the agreement is bounded by ε times the weights rather than
    relative to the (tiny) terms.
    """
    (value, grads), (value_np, grads_np) = fused, generic
    weight = np.broadcast_to(weight, (len(grads_np[0]),))
    floor = 2e-15 * np.sqrt(value_np * np.sum(weight)) + 1e-30 * np.sum(weight)
    assert value == pytest.approx(value_np, rel=1e-13, abs=floor)
    for grad, grad_np in zip(grads, grads_np, strict=True):
        assert grad.shape == grad_np.shape
        atol = 1e-12 * np.max(np.abs(grad_np)) + 1e-15 * 2.0 * np.max(weight)
        np.testing.assert_allclose(grad, grad_np, rtol=0, atol=atol)
