#!/usr/bin/python3
"""docs/results.md's preconditioner table is the one tools/precond_study.py renders from docs/precond.csv,
and docs/solver.md's numbers for it come from the same file (a number that does not match fails)."""
import os
import re
import unittest

import tool_script

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
study = tool_script.load("precond_study")


class PrecondNumbers(unittest.TestCase):
    def setUp(self):
        self.rows = study.read(os.path.join(ROOT, "docs", "precond.csv"))

    def test_readme_table_is_rendered_from_the_data(self):
        with open(os.path.join(ROOT, "docs", "results.md")) as f:
            text = f.read()
        a, b = text.index(study.BEGIN) + len(study.BEGIN), text.index(study.END)
        self.assertEqual(text[a:b].strip(), study.readme_table(self.rows).strip())

    def test_solver_md_quotes_the_data(self):
        # Every "<value> s" wall time and "<n> sweeps" count in the preconditioner section of
        # docs/solver.md is a value of the CSV.
        with open(os.path.join(ROOT, "docs", "solver.md")) as f:
            text = f.read()
        section = text[text.index("## The acoustic Schur-complement preconditioner"):]
        walls = {r["wall_s"] for r in self.rows}
        sweeps = {r["sweeps"] for r in self.rows}
        for w in re.findall(r"(\d+\.\d{3}) s\b", section):
            self.assertIn(w, walls, w)
        for s in re.findall(r"\b(\d+) sweeps\b", section):
            self.assertIn(s, sweeps, s)


if __name__ == "__main__":
    unittest.main()
