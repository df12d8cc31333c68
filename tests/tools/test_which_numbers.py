"""docs/results.md's "which scheme when" table is the one docs/accuracy/which_scheme.md holds, and that
one is what the selection (tools/impsph_tools/accuracy.py: which_scheme_when) renders from the studies'
accuracy.csv files: a change of the rule or of a table shows here."""
import os
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools"))

from impsph_tools import accuracy  # noqa: E402

STUDIES = [(scene, mach) for scene in ("normal-impact", "acoustic-wave", "taylor-green") for mach in (0.1, 0.01)]


def table_rows(text):
    return [line for line in text.splitlines() if line.startswith("| ")]


class WhichNumbers(unittest.TestCase):
    def test_the_report_is_the_rendering_of_the_tables(self):
        studies = [(scene, mach, accuracy.read_rows(os.path.join(ROOT, "docs", "accuracy", f"{scene}_ma{mach:g}",
                                                                 "accuracy.csv"))) for scene, mach in STUDIES]
        with open(os.path.join(ROOT, "docs", "accuracy", "which_scheme.md")) as f:
            report = table_rows(f.read())
        self.assertEqual(report, table_rows(accuracy.which_scheme_when(studies)))

    def test_results_cites_the_report(self):
        with open(os.path.join(ROOT, "docs", "results.md")) as f:
            text = f.read()
        block = text[text.index("<!-- which:begin -->"):text.index("<!-- which:end -->")]
        with open(os.path.join(ROOT, "docs", "accuracy", "which_scheme.md")) as f:
            self.assertEqual(table_rows(block), table_rows(f.read()))


if __name__ == "__main__":
    unittest.main()
