#!/usr/bin/python3
"""Test of tools/schur_study.py on its quick set (nx 32, CFL 10 and 50, a few seconds).

Runs `schur_study.py --quick --out TMP/schur_study.csv` and checks the two CSVs' form, that every
row converged in a positive whole number of iterations, and that the two-level cycle with line
smoothing needs fewer iterations than plain CG at CFL 50.
"""
import csv
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
# Beside the tool (tools/) or two levels below the repository (tests/tools/).
TOOL = next(p for p in (os.path.join(HERE, "schur_study.py"), os.path.join(HERE, "..", "..", "tools", "schur_study.py"))
            if os.path.exists(p))
HEADER = ["study", "nx", "cfl", "variant", "iterations", "coarse_size", "setup_s", "solve_s"]
STUDIES = {"plain_cg", "gamg", "equivalent", "twolevel_cheb", "twolevel_line", "twolevel_patch"}


class QuickStudy(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = os.path.join(cls.tmp.name, "schur_study.csv")
        cls.proc = subprocess.run([sys.executable, TOOL, "--quick", "--out", cls.out],
                                  capture_output=True, text=True, timeout=600)
        with open(cls.out) as f:
            cls.lines = f.read().splitlines()
        cls.rows = list(csv.DictReader(line for line in cls.lines if not line.startswith("#")))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_runs(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)

    def test_header(self):
        self.assertEqual(self.lines[0], ",".join(HEADER))

    def test_quick_set(self):
        self.assertEqual({(r["nx"], r["cfl"]) for r in self.rows}, {("32", "10"), ("32", "50")})
        studies = {r["study"] for r in self.rows}
        # Without petsc4py the gamg rows are skipped, and the CSV says so.
        skipped = any(line.startswith("#") and "install python3-petsc4py" in line for line in self.lines)
        self.assertEqual(studies, STUDIES - {"gamg"} if skipped else STUDIES)

    def test_iterations_are_positive_integers(self):
        self.assertTrue(self.rows)
        for r in self.rows:
            self.assertRegex(r["iterations"], r"^[0-9]+$", r)
            self.assertGreater(int(r["iterations"]), 0, r)
            self.assertGreaterEqual(float(r["setup_s"]), 0.0, r)
            self.assertGreaterEqual(float(r["solve_s"]), 0.0, r)

    def test_line_two_level_beats_plain_cg_at_cfl_50(self):
        at50 = [r for r in self.rows if r["cfl"] == "50"]
        plain = [int(r["iterations"]) for r in at50 if r["study"] == "plain_cg"]
        line = [int(r["iterations"]) for r in at50 if r["study"] == "twolevel_line"]
        self.assertEqual(len(plain), 1)
        self.assertTrue(line)
        self.assertLess(max(line), plain[0])

    def test_symbol_csv_beside_out(self):
        with open(os.path.join(self.tmp.name, "schur_symbol.csv")) as f:
            rows = list(csv.reader(f))
        self.assertEqual(rows[0], ["path", "k", "wide", "narrow", "parity"])
        self.assertEqual([(p, int(k)) for p, k, *_ in rows[1:]],
                         [(p, k) for p in ("kx", "diagonal", "edge") for k in range(33)])
        # A is positive semi-definite and vanishes on the constant mode.
        for _, k, *vals in rows[1:]:
            self.assertTrue(all(float(v) >= 0.0 for v in vals))
        self.assertEqual([float(v) for v in rows[1][2:]], [0.0, 0.0, 0.0])


if __name__ == "__main__":
    unittest.main()
