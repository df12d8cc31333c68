"""examples/python/operators.py runs, and its check of skew-adjointness holds."""
import os
import re
import subprocess
import sys

from support import MODULE_DIR, REPO


def test_operators_example():
    env = dict(os.environ, PYTHONPATH=MODULE_DIR)
    r = subprocess.run([sys.executable, os.path.join(REPO, "examples", "python", "operators.py"), "--nx", "48"],
                       env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    lhs = float(re.search(r"sum V u.<grad p> = (\S+)", r.stdout).group(1))
    rhs = float(re.search(r"-sum V p <div u> = (\S+)", r.stdout).group(1))
    assert lhs > 1 and abs(lhs - rhs) <= 1e-12 * abs(lhs)
    assert "N = 2304" in r.stdout
