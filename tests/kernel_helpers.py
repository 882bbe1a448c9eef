"""What the compiled-kernel tests share."""

import os
import subprocess
import sys


def printed_without_numba(code: str) -> list[str]:
    """The words ``code`` prints in a fresh interpreter with ``CASTELJAU_NUMBA=0``."""
    env = {**os.environ, "CASTELJAU_NUMBA": "0"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()
