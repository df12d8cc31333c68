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


def test_normal_impact_example(tmp_path):
    png = tmp_path / "energy.png"
    env = dict(os.environ, PYTHONPATH=MODULE_DIR)
    r = subprocess.run([sys.executable, os.path.join(REPO, "examples", "python", "normal_impact.py"), "--nx", "20",
                        "--t-end", "0.6", "--png", str(png)], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    m = re.search(r"imp-geometric: (\d+) particles, (\d+) steps, state drift (\S+), status ok", r.stdout)
    assert m, r.stdout
    assert int(m.group(2)) == 3 and abs(float(m.group(3))) < 1e-6
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
