"""tools/python_overhead.py measures both sides on the same particles and writes its CSV."""
import csv
import os
import subprocess
import sys

from support import MODULE_DIR, REPO


def test_overhead_tool_on_a_small_case(tmp_path):
    reference = os.environ.get("IMPSPH_GRAD_DIV_REFERENCE")
    out = tmp_path / "o.csv"
    subprocess.run([sys.executable, os.path.join(REPO, "tools", "python_overhead.py"), "run", "--nx", "6,12",
                    "--dtypes", "float64", "--rounds", "2", "--calls", "5", "--out", str(out), "--module-dir",
                    MODULE_DIR, "--reference", reference], check=True, capture_output=True)
    rows = list(csv.DictReader(open(out)))
    assert [int(r["n"]) for r in rows] == [36, 144]
    for r in rows:
        assert float(r["cpp_us"]) > 0 and float(r["python_us"]) > 0
        assert float(r["cpp_us_min"]) <= float(r["cpp_us"]) <= float(r["cpp_us_max"])
        assert abs(float(r["overhead_pct"]) - 100 * (float(r["python_us"]) / float(r["cpp_us"]) - 1)) < 0.1
