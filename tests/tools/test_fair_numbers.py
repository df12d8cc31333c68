"""The README's and docs/results.md's "where the IMP pays" cite docs/fair/fair.csv: the ratios are what
the selection (tools/impsph_tools/fair.py: choose) gives from the table, and docs/fair/which_scheme.md
is the report rendered from it."""
import os
import re
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools"))

from impsph_tools import fair  # noqa: E402


def ratios(rows, mach, target=0.01):
    """{nx: rk4's wall time over the chosen run's} at every nx."""
    out = {}
    for nx in fair.NXS:
        _, best, rk4 = fair.choose(rows, mach, target, nx)
        out[nx] = (rk4["wall_s"] / best["wall_s"], best)
    return out


def text(path):
    with open(os.path.join(ROOT, path)) as f:
        return " ".join(f.read().split())


class FairNumbers(unittest.TestCase):
    def setUp(self):
        self.rows = fair.read(os.path.join(ROOT, "docs", "fair", "fair.csv"))

    def test_report_is_the_rendering_of_the_tables(self):
        windows = [[r[0], int(r[1]), *r[2:]] for r in
                   (list(row.values()) for row in _read_csv(os.path.join(ROOT, "docs", "fair", "windows.csv")))]
        with open(os.path.join(ROOT, "docs", "fair", "which_scheme.md")) as f:
            report = f.read()
        body = report[report.index("## Windows"):]
        rendered = fair.report(self.rows, [[float(w[0]), w[1], float(w[2]), *w[3:]] for w in windows], "")
        self.assertEqual(body, rendered[rendered.index("## Windows"):])

    def test_readme(self):
        s = text("README.md")
        low, high, n0, n1 = re.search(r"\(CFL 500\) reaches a 1 % velocity error ([\d.]+) to ([\d.]+) times faster "
                                      r"than RK4 at its largest stable step, at nx (\d+) to (\d+)", s).groups()
        r = ratios(self.rows, 0.001)
        self.assertEqual((int(n0), int(n1)), (min(r), max(r)))
        self.assertTrue(all(b["line"] == "imp schur (positions mid)" and b["cfl"] == 500 for _, b in r.values()))
        self.assertEqual(float(low), round(min(v for v, _ in r.values()), 1))
        self.assertEqual(float(high), round(max(v for v, _ in r.values()), 1))
        (most,) = re.search(r"the IMP at best ([\d.]+) times faster at nx 256", s).groups()
        best = max(ratios(self.rows, mach)[256][0] for mach in (0.1, 0.01))
        for mach in (0.1, 0.01):
            r = ratios(self.rows, mach)
            self.assertEqual((r[64][1]["line"], r[128][1]["line"]), ("rk4", "rk4"), mach)
        self.assertEqual(float(most), round(best, 2))

    def test_results(self):
        s = text(os.path.join("docs", "results.md"))
        (most,) = re.search(r"where the IMP's defaults \(adaptive Anderson, CFL 10 requested\) are ([\d.]+) times "
                            r"cheaper", s).groups()
        r = ratios(self.rows, 0.01)
        self.assertEqual(r[256][1]["line"], "imp defaults")
        self.assertEqual(float(most), round(r[256][0], 2))
        at = {(x["nx"]): x for x in self.rows if x["mach"] == 0.001 and x["line"] == "rk4" and x["cfl"] == 2.5}
        chosen = ratios(self.rows, 0.001)[256][1]
        wall, rk4_wall, u, rk4_u = re.search(r"nx 256: ([\d.]+) s against ([\d.]+) s, velocity errors ([\d.e-]+) "
                                             r"and ([\d.e-]+)\)", s).groups()
        self.assertEqual(float(wall), float(f"{chosen['wall_s']:.3g}"))
        self.assertEqual(float(rk4_wall), float(f"{at[256]['wall_s']:.3g}"))
        self.assertEqual(float(u), float(f"{chosen['velocity_error']:.2g}"))
        self.assertEqual(float(rk4_u), float(f"{at[256]['velocity_error']:.2g}"))


def _read_csv(path):
    import csv
    with open(path) as f:
        return list(csv.DictReader(f))


if __name__ == "__main__":
    unittest.main()
