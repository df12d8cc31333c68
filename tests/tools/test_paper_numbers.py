"""docs/paper_preset/README.md cites the paper preset's runs: each number against the files beside it
(impact.csv, fig1_lag.csv and each run's summary.json), to the digits it prints."""
import csv
import json
import os
import re
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOCS = os.path.join(ROOT, "docs", "paper_preset")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from test_impact_numbers import printed  # noqa: E402  (the README's rounding rule, one place)


class PaperNumbers(unittest.TestCase):
    def setUp(self):
        with open(os.path.join(DOCS, "impact.csv")) as f:
            self.t = {(r["panel"], r["scheme"]): r for r in csv.DictReader(f)}
        with open(os.path.join(DOCS, "fig1_lag.csv")) as f:
            self.lag = [r for r in csv.DictReader(f) if r["panel"] == "paper"]
        with open(os.path.join(DOCS, "README.md")) as f:
            self.text = " ".join(f.read().split())

    def value(self, panel, scheme, key):
        return float(self.t[(panel, scheme)][key])

    def summary(self, panel, scheme):
        with open(os.path.join(DOCS, panel, scheme, "summary.json")) as f:
            return json.load(f)

    def find(self, pattern):
        m = re.search(pattern, self.text)
        self.assertIsNotNone(m, pattern)
        return m.groups()

    def test_the_set_up_is_the_papers(self):
        for (panel, scheme) in self.t:
            p = self.summary(panel, scheme)["params"]
            self.assertEqual((p["nx"], p["hdx"], p["mach"], p["cfl"], p["positions"], p["dt_control"], p["t_end"]),
                             (400, 4.0, 0.01, 10.0, "start", "fixed", 3.0), (panel, scheme))
            self.assertEqual(self.summary(panel, scheme)["threads"], 1)
        p = self.summary("paper", "imp-geometric")["params"]
        self.assertEqual((p["solver"], p["relax"], p["alpha"], p["alpha_ratio"], p["max_iters"]),
                         ("relax", "geometric", 0.99, 0.999, 1600))
        (end,) = self.find(r"shrinks by 0\.999 an iteration, to ([\d.e-]+) at the last")
        self.assertTrue(printed(end, 0.01 * 0.999 ** 1599))

    def test_paper_panel(self):
        sweeps, old_s, new_s = self.find(r"Each rule took (\d+) sweeps, (\d+) s \(old\) and (\d+) s \(new\)")
        self.assertEqual(int(sweeps), int(self.value("paper", "imp-geometric", "sweeps")))
        self.assertEqual(int(old_s), round(self.value("paper", "imp-arithmetic", "wall_s")))
        self.assertEqual(int(new_s), round(self.value("paper", "imp-geometric", "wall_s")))
        (worst,) = self.find(r"The worst residual a step ended at is ([\d.e-]+) for both rules")
        for scheme in ("imp-arithmetic", "imp-geometric"):
            self.assertTrue(printed(worst, self.value("paper", scheme, "residual_worst")), scheme)
        old_end, old_max, new_end = self.find(r"old IMP's state energy ends at ([-\d.e]+) of E0 and reaches "
                                              r"([\d.e-]+) on the way; the new IMP's ends at ([-\d.e]+)")
        self.assertTrue(printed(old_end, self.value("paper", "imp-arithmetic", "drift_final")))
        self.assertTrue(printed(old_max, abs(self.value("paper", "imp-arithmetic", "drift_max"))))
        self.assertTrue(printed(new_end, self.value("paper", "imp-geometric", "drift_final")))
        self.assertEqual(self.value("paper", "imp-geometric", "drift_final"),
                         self.value("paper", "imp-geometric", "drift_max"))  # "which is also its largest"

    def test_fig1_lag(self):
        low, high = map(float, self.find(r"step by step, is between ([\d.]+) and ([\d.]+)\."))
        ratios = [float(r["new_over_old_median"]) for r in self.lag]
        self.assertLessEqual(low, min(ratios))
        self.assertGreaterEqual(high, max(ratios))
        first, steps, last = map(int, self.find(r"above the old one's in (\d+) of the (\d+) steps, at the last in "
                                                r"(\d+)\."))
        self.assertEqual((first, steps), (int(self.lag[0]["steps_new_above"]), int(self.lag[0]["steps"])))
        self.assertEqual(int(self.lag[0]["iteration"]), 0)
        self.assertEqual((int(self.lag[-1]["iteration"]), last), (1599, int(self.lag[-1]["steps_new_above"])))

    def test_converged_panel(self):
        new_sw, old_sw, new_s, old_s, ratio, share = self.find(
            r"(\d+) sweeps for the new rule and (\d+) for the old, (\d+) s and (\d+) s, ([\d.]+) times less wall "
            r"time than the paper's relaxation, with the preconditioner taking (\d+) %")
        self.assertEqual(int(new_sw), int(self.value("preconditioned", "imp-geometric", "sweeps")))
        self.assertEqual(int(old_sw), int(self.value("preconditioned", "imp-arithmetic", "sweeps")))
        self.assertEqual(int(new_s), round(self.value("preconditioned", "imp-geometric", "wall_s")))
        self.assertEqual(int(old_s), round(self.value("preconditioned", "imp-arithmetic", "wall_s")))
        for scheme in ("imp-arithmetic", "imp-geometric"):
            self.assertTrue(printed(ratio, self.value("paper", scheme, "wall_s") /
                                    self.value("preconditioned", scheme, "wall_s")), scheme)
            self.assertEqual(int(share), round(100 * self.summary("preconditioned", scheme)["preconditioner_share"]))
        within, final, old_max, old_end = self.find(r"The new IMP's state energy stays within ([\d.e-]+) of E0 \(final "
                                                    r"([-\d.e]+)\); the old IMP's still swings to ([\d.e-]+) and ends "
                                                    r"at ([-\d.e]+),")
        self.assertTrue(printed(within, abs(self.value("preconditioned", "imp-geometric", "drift_max"))))
        self.assertTrue(printed(final, self.value("preconditioned", "imp-geometric", "drift_final")))
        self.assertTrue(printed(old_max, abs(self.value("preconditioned", "imp-arithmetic", "drift_max"))))
        self.assertTrue(printed(old_end, self.value("preconditioned", "imp-arithmetic", "drift_final")))
        self.assertEqual({r["status"] for r in self.t.values()}, {"ok"})


    def test_readme_cites_the_same_runs(self):
        with open(os.path.join(ROOT, "README.md")) as f:
            text = " ".join(f.read().split())
        m = re.search(r"relaxation takes (\d+) s for the new IMP and leaves its state energy at ([-\d.e]+) \(the "
                      r"old IMP's reaches ([\d.e-]+)\), because its steps stop at residuals up to ([\d.e-]+)\. The "
                      r"same set-up converged .*? takes (\d+) s and holds the new IMP's state energy within "
                      r"([\d.e-]+), while the old IMP's still reaches ([\d.e-]+)\.", text)
        self.assertIsNotNone(m)
        paper_s, new_end, old_max, worst, conv_s, within, conv_old = m.groups()
        self.assertEqual(int(paper_s), round(self.value("paper", "imp-geometric", "wall_s")))
        self.assertTrue(printed(new_end, self.value("paper", "imp-geometric", "drift_final")))
        self.assertTrue(printed(old_max, abs(self.value("paper", "imp-arithmetic", "drift_max"))))
        self.assertTrue(printed(worst, max(self.value("paper", s, "residual_worst")
                                           for s in ("imp-arithmetic", "imp-geometric"))))
        self.assertEqual(int(conv_s), round(self.value("preconditioned", "imp-geometric", "wall_s")))
        self.assertTrue(printed(within, abs(self.value("preconditioned", "imp-geometric", "drift_max"))))
        self.assertTrue(printed(conv_old, abs(self.value("preconditioned", "imp-arithmetic", "drift_max"))))


if __name__ == "__main__":
    unittest.main()
