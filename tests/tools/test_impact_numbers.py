"""The README's "What it shows" cites the main job's numbers: each one against docs/impact.csv
(written by `tools/impact.sh --docs docs`), to the digits the README prints."""

import csv
import math
import os
import re
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def table():
    with open(os.path.join(ROOT, "docs", "impact.csv")) as f:
        return {(r["panel"], r["scheme"]): r for r in csv.DictReader(f)}


def section():
    with open(os.path.join(ROOT, "README.md")) as f:
        text = f.read()
    start = text.index("## What it shows")
    return " ".join(text[start:text.index("\n## ", start + 1)].split())


def printed(text, value):
    """Whether value, rounded to the significant digits of text, is text."""
    digits = len(re.sub(r"^[-+]?0*\.?0*", "", text.split("e")[0].replace(".", ""))) or 1
    return math.isclose(float(f"{value:.{digits - 1}e}"), float(text), rel_tol=1e-12)


class ImpactNumbers(unittest.TestCase):
    def setUp(self):
        self.t = table()
        self.s = section()

    def find(self, pattern):
        m = re.search(pattern, self.s)
        self.assertIsNotNone(m, pattern)
        return m.groups()

    def test_printed_rounds_to_the_digits_shown(self):  # the comparison itself can fail
        self.assertTrue(printed("-0.82", -0.008218 * 100))
        self.assertFalse(printed("-1.2", -0.008218 * 100))
        self.assertTrue(printed("6.4e5", 6.36e5))
        self.assertFalse(printed("6e-16", 8.9e-16))

    def test_converged_panel(self):
        new, old = self.t[("converged", "imp-geometric")], self.t[("converged", "imp-arithmetic")]
        cfl, steps, rejected, sweeps = self.find(
            r"settles at CFL ([\d.]+) \((\d+) accepted steps, (\d+) rejected attempts, [^)]*?, (\d+) sweeps in all\)")
        self.assertEqual(float(cfl), float(new["cfl_mean"]))
        self.assertEqual((int(steps), int(rejected), int(sweeps)),
                         (int(new["steps"]), int(new["rejected_steps"]), int(new["sweeps"])))
        within, largest, final = self.find(r"stays within ([\d.e-]+) of E0 through t c0 = 3 \(largest drift "
                                           r"([-\d.e]+), final ([-\d.e]+)\)")
        self.assertLessEqual(abs(float(new["drift_max"])), float(within))
        self.assertTrue(printed(largest, float(new["drift_max"])))
        self.assertTrue(printed(final, float(new["drift_final"])))
        pct, old_final, ratio = self.find(r"the old IMP's drifts to ([-\d.]+) % and ends at ([-\d.e]+), ([\d.e]+) "
                                          r"times the new rule's")
        self.assertTrue(printed(pct, 100 * float(old["drift_max"])))
        self.assertTrue(printed(old_final, float(old["drift_final"])))
        self.assertTrue(printed(ratio, float(old["drift_final"]) / float(new["drift_final"])))
        (integrated,) = self.find(r"at E0 to ([\d.e-]+) \(the skew-adjointness")
        worst = max(float(new["int_drift_max"]), float(old["int_drift_max"]))
        self.assertLessEqual(worst, float(integrated))
        self.assertTrue(printed(integrated, math.ceil(worst / 1e-16) * 1e-16))

    def test_paper_panel(self):
        new, old = self.t[("paper", "imp-geometric")], self.t[("paper", "imp-arithmetic")]
        new_final, old_final, times = self.find(r"ends at \+([\d.e-]+); the old IMP's ends at \+([\d.e-]+) \((\d+) "
                                                r"times more\)")
        self.assertTrue(printed(new_final, float(new["drift_final"])))
        self.assertTrue(printed(old_final, float(old["drift_final"])))
        self.assertEqual(int(times), int(float(old["drift_final"]) / float(new["drift_final"])))

    def test_fig1_lag(self):
        with open(os.path.join(ROOT, "docs", "fig1_lag.csv")) as f:
            lag = [r for r in csv.DictReader(f) if r["panel"] == "paper"]
        first, last, behind, steps = self.find(r"the median ratio of the new rule's residual to the old one's is "
                                               r"([\d.]+) at the first iteration and ([\d.]+) at the last, where the "
                                               r"new rule is behind in (\d+) of the (\d+) steps")
        self.assertEqual((int(lag[0]["iteration"]), int(lag[-1]["iteration"])), (0, 1599))
        self.assertTrue(printed(first, float(lag[0]["new_over_old_median"])))
        self.assertTrue(printed(last, float(lag[-1]["new_over_old_median"])))
        self.assertEqual((int(behind), int(steps)), (int(lag[-1]["steps_new_above"]), int(lag[-1]["steps"])))
        self.assertGreater(float(last), 1)  # "lags": behind at the end

    def test_every_run_ended_ok(self):
        self.assertEqual({r["status"] for r in self.t.values()}, {"ok"})


if __name__ == "__main__":
    unittest.main()
