#!/usr/bin/python3
"""bench/README.md's side-by-side table is what `tools/bench.py sidebyside` renders from the
committed rounds (the command in the README, run as written), and the numbers its prose quotes
come from those rounds and from the committed profile."""
import glob
import os
import re
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools"))
from impsph_tools import bench  # noqa: E402

README = os.path.join(ROOT, "bench", "README.md")
RESULTS = os.path.join(ROOT, "bench", "results", "side_by_side")


def expand(arg):
    """A shell brace list, a{1,2}b -> [a1b, a2b]."""
    m = re.search(r"\{([^}]*)\}", arg)
    if not m:
        return [arg]
    return [x for part in m.group(1).split(",") for x in expand(arg[:m.start()] + part + arg[m.end():])]


class SideBySide(unittest.TestCase):
    def setUp(self):
        with open(README) as f:
            self.text = f.read()
        self.section = self.text[self.text.index("### Side by side with"):self.text.index("### Noise")]

    def command(self):
        line = [ln for ln in self.section.splitlines() if ln.startswith("tools/bench.py sidebyside")][0]
        args = line.split()[2:]
        opts = {"--base": [], "--new": [], "--labels": []}
        key = None
        for a in args:
            if a in opts:
                key = a
                continue
            opts[key] += [os.path.join(ROOT, x) if key != "--labels" else x for x in expand(a)]
        return opts

    def test_table_is_rendered_from_the_committed_rounds(self):
        o = self.command()
        self.assertEqual(len(o["--base"]), 3)
        for f in o["--base"] + o["--new"]:
            self.assertTrue(os.path.exists(f), f)
        self.assertEqual(sorted(glob.glob(os.path.join(RESULTS, "*.json"))), sorted(o["--base"] + o["--new"]))
        rows = bench.side_by_side([bench.load_results(f) for f in o["--base"]],
                                  [bench.load_results(f) for f in o["--new"]])
        a = self.section.index(bench.SIDE_BY_SIDE_BEGIN) + len(bench.SIDE_BY_SIDE_BEGIN)
        b = self.section.index(bench.SIDE_BY_SIDE_END)
        self.assertEqual(self.section[a:b].strip(), bench.format_side_by_side(rows, tuple(o["--labels"])))

    def test_profile_shares_are_the_profiles(self):
        with open(os.path.join(RESULTS, "profile_imp.txt")) as f:
            shares = {float(m.group(1)) for m in re.finditer(r"^(\d+\.\d) % ", f.read(), re.M)}
        bullet = self.section[self.section.index("- **The IMP iteration**"):self.section.index("- **The sweeps' fraction")]
        quoted = [float(x) for x in re.findall(r"(\d+\.\d) %", bullet)]
        together = re.search(r"together (\d+\.\d) %", bullet)
        self.assertTrue(together, bullet)
        for q in quoted:
            if q != float(together.group(1)):
                self.assertIn(q, shares, q)
        # the mid state, the residual pass and the skin check
        parts = [float(re.search(rf"{w} (\d+\.\d) %", bullet).group(1))
                 for w in ("the mid state", "the residual pass", "the skin check")]
        self.assertAlmostEqual(sum(parts), float(together.group(1)), delta=0.051)

    def test_lanes_quoted_are_the_rounds(self):
        o = self.command()
        rows = bench.representative_rows(bench.load_results(o["--new"][0]))
        name = "GradDiv/path:simd/real:float/dim:2/hdx:2/n:100000/{}omp:1/real_time"
        full, tight = rows[name.format("")], rows[name.format("lists:tight/")]
        m = re.search(r"(\d+) % of\s+them with the whole skin, (\d+) % with the tight lists", self.section)
        self.assertTrue(m)
        self.assertEqual(int(m.group(1)), round(100 * (1 - full["useful_fraction"])))
        self.assertEqual(int(m.group(2)), round(100 * (1 - tight["useful_fraction"])))
        per = re.search(r"about (\d+) times a particle", self.section)
        self.assertEqual(int(per.group(1)), round(tight["useful_per_particle"] / tight["useful_fraction"]))


if __name__ == "__main__":
    unittest.main()
