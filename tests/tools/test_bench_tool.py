#!/usr/bin/python3
"""Tests of tools/bench.py on small synthetic inputs (no real benchmark is run)."""
import json
import os
import stat
import subprocess
import sys
import tempfile
import textwrap
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOL = os.path.join(ROOT, "tools", "bench.py")
sys.path.insert(0, os.path.join(ROOT, "tools"))

from impsph_tools import bench  # noqa: E402


def row(name, real_time, items=None, unit="ms", **extra):
    r = {"name": name, "run_name": name, "run_type": "iteration", "repetitions": 1,
         "iterations": 10, "real_time": real_time, "cpu_time": real_time, "time_unit": unit}
    if items is not None:
        r["items_per_second"] = items
    r.update(extra)
    return r


def aggregate(name, kind, real_time, items=None):
    r = row(name, real_time, items)
    r.update({"name": f"{name}_{kind}", "run_type": "aggregate", "aggregate_name": kind})
    return r


def doc(*rows):
    return {"context": {"simd_arch": "avx512"}, "benchmarks": list(rows)}


class ToolCase(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def write(self, name, content):
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(content if isinstance(content, str) else json.dumps(content))
        return path

    def tool(self, *args):
        return subprocess.run([sys.executable, TOOL, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)


class CompareTest(ToolCase):
    def test_slower_beyond_threshold_fails(self):
        base = self.write("b.json", doc(row("A/n:1", 10.0), row("B/n:1", 10.0)))
        new = self.write("n.json", doc(row("A/n:1", 10.5), row("B/n:1", 11.5)))
        p = self.tool("compare", base, new, "--threshold", "0.10")
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        self.assertIn("B/n:1", p.stdout.split("FAIL")[1])
        self.assertNotIn("A/n:1", p.stdout.split("FAIL")[1])

    def test_within_threshold_and_faster_pass(self):
        base = self.write("b.json", doc(row("A", 10.0), row("B", 10.0)))
        new = self.write("n.json", doc(row("A", 10.9), row("B", 5.0)))
        p = self.tool("compare", base, new)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn("improved", p.stdout)

    def test_time_units_are_normalised(self):
        base = self.write("b.json", doc(row("A", 1.0, unit="ms")))
        new = self.write("n.json", doc(row("A", 1050.0, unit="us")))
        self.assertEqual(self.tool("compare", base, new).returncode, 0)

    def test_throughput_smaller_is_worse(self):
        base = self.write("b.json", doc(row("A", 10.0, items=1e9)))
        worse = self.write("w.json", doc(row("A", 10.0, items=0.8e9)))
        better = self.write("g.json", doc(row("A", 10.0, items=2e9)))
        self.assertEqual(self.tool("compare", base, worse, "--metric", "items_per_second").returncode, 1)
        self.assertEqual(self.tool("compare", base, better, "--metric", "items_per_second").returncode, 0)

    def test_instructions_metric(self):
        base = self.write("b.json", doc(row("A", 1.0, instructions=1e6)))
        new = self.write("n.json", doc(row("A", 9.0, instructions=1.05e6)))
        self.assertEqual(self.tool("compare", base, new, "--metric", "instructions").returncode, 0)
        new2 = self.write("n2.json", doc(row("A", 1.0, instructions=1.2e6)))
        self.assertEqual(self.tool("compare", base, new2, "--metric", "instructions").returncode, 1)

    def test_medians_of_repetitions_are_used(self):
        # The mean is dragged by one outlier; the median is what counts.
        base = self.write("b.json", doc(row("A", 10.0), aggregate("A", "mean", 10.0), aggregate("A", "median", 10.0)))
        new = self.write("n.json", doc(row("A", 30.0), row("A", 10.2), row("A", 10.1),
                                       aggregate("A", "mean", 16.8), aggregate("A", "median", 10.2)))
        p = self.tool("compare", base, new)
        self.assertEqual(p.returncode, 0, p.stdout)
        rows, _ = bench.compare(bench.load_results(base), bench.load_results(new))
        self.assertEqual([r[0] for r in rows], ["A"])
        self.assertAlmostEqual(rows[0][2], 10.2e6)

    def test_only_common_benchmarks_compared(self):
        base = self.write("b.json", doc(row("A", 10.0), row("Gone", 1.0)))
        new = self.write("n.json", doc(row("A", 10.0), row("New", 100.0)))
        p = self.tool("compare", base, new)
        self.assertEqual(p.returncode, 0)
        self.assertIn("only one of the files", p.stdout)

    def test_errored_rows_are_ignored(self):
        base = self.write("b.json", doc(row("A", 10.0), row("B", 1.0)))
        new = self.write("n.json", doc(row("A", 10.0), dict(row("B", 100.0), error_occurred=True)))
        self.assertEqual(self.tool("compare", base, new).returncode, 0)

    def test_bad_input_exits_2(self):
        good = self.write("g.json", doc(row("A", 1.0)))
        other = self.write("o.json", doc(row("B", 1.0)))
        broken = self.write("x.json", "{not json")
        wrong = self.write("w.json", {"rows": []})
        missing = os.path.join(self.dir, "missing.json")
        for args in ([missing, good], [good, broken], [wrong, good], [good, other],
                     [good, good, "--metric", "instructions"]):
            p = self.tool("compare", *args)
            self.assertEqual(p.returncode, 2, (args, p.stdout, p.stderr))


class RunAndPlotTest(ToolCase):
    def fake_binary(self):
        # Writes a minimal benchmark JSON to --benchmark_out and records its arguments.
        script = textwrap.dedent(f"""\
            #!{sys.executable}
            import json, sys
            out = [a.split("=", 1)[1] for a in sys.argv if a.startswith("--benchmark_out=")][0]
            with open(out, "w") as f:
                json.dump({{"context": {{"simd_arch": "sse2"}}, "benchmarks": [
                    {{"name": "GradDiv/path:simd/real:float/dim:2/hdx:2/n:10000/omp:1/real_time",
                      "run_type": "iteration", "iterations": 1, "real_time": 1.0, "cpu_time": 1.0,
                      "time_unit": "ms", "items_per_second": 1e9, "particles": 10000.0}}],
                    "argv": sys.argv[1:]}}, f)
            """)
        path = self.write("fake_bench", script)
        os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR)
        return path

    def test_run_adds_machine_context(self):
        out = os.path.join(self.dir, "r.json")
        p = self.tool("run", "--out", out, "--bench", self.fake_binary(), "--filter", "GradDiv",
                      "--repetitions", "3")
        self.assertEqual(p.returncode, 0, p.stderr)
        with open(out) as f:
            d = json.load(f)
        self.assertEqual(d["context"]["simd_arch"], "sse2")
        for key in ("nproc", "load_avg_start", "load_avg_end"):
            self.assertIn(key, d["context"])
        self.assertIn("--benchmark_filter=GradDiv", d["argv"])
        self.assertIn("--benchmark_repetitions=3", d["argv"])

    def test_run_without_binary_exits_2(self):
        p = self.tool("run", "--out", os.path.join(self.dir, "r.json"), "--bench", os.path.join(self.dir, "none"))
        self.assertEqual(p.returncode, 2)

    def test_plot_writes_pngs(self):
        rows = []
        for n in (1e4, 1e5):
            for path, speed in (("scalar", 1e8), ("simd", 1e9)):
                rows.append(row(f"GradDiv/path:{path}/real:float/dim:2/hdx:2/n:{int(n)}/omp:1/real_time", 1.0,
                                items=speed, particles=n))
            rows.append(row(f"ImpIterations/real:float/dim:2/nx:100/n:{int(n)}/k:20/omp:2/real_time", 1.0,
                            items=500.0, particles=n))
        src = self.write("p.json", doc(*rows))
        out = os.path.join(self.dir, "plots")
        p = self.tool("plot", src, "--out", out)
        self.assertEqual(p.returncode, 0, p.stderr)
        for name in ("sweep_throughput.png", "imp_iterations.png"):
            with open(os.path.join(out, name), "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")


class TargetsTest(ToolCase):
    def test_targets_report_met_and_not_met(self):
        base = "GradDiv/path:{}/real:{}/dim:2/hdx:2/n:100000/omp:{}/real_time"
        imp = "ImpIterations/real:float/dim:2/nx:316/n:100000/k:20/{}omp:{}/real_time"
        src = self.write("t.json", doc(
            row(base.format("simd", "float", 1), 1.0, items=1.2e9, useful_gflops=30.0),
            row(base.format("scalar", "float", 1), 1.0, items=1e8),
            row(base.format("simd", "double", 1), 1.0, items=0.5e9),
            row(base.format("simd", "float", 2), 1.0, items=2.3e9),
            row("PeakFma/real:float/omp:1/real_time", 1.0, gflops=100.0),
            row(imp.format("", 2), 1.0, items=250.0, iteration_in_sweeps=1.4)))
        p = self.tool("targets", src)
        self.assertEqual(p.returncode, 0, p.stderr)
        checked = [ln for ln in p.stdout.splitlines() if ln.startswith(("MET", "NOT MET"))]
        # fraction of peak 0.3 (goal 0.33), double / float, 2 threads / 1, SIMD / scalar, an IMP
        # iteration of 1.4 sweeps (goal 1.25)
        self.assertEqual([ln.startswith("MET") for ln in checked], [False, False, True, True, False])
        self.assertIn("0.3 (target >= 0.33)", checked[0])
        self.assertIn("1.4 (target <= 1.25)", checked[4])
        self.assertEqual(self.tool("targets", self.write("e.json", doc(row("A", 1.0)))).returncode, 2)
        # With a baseline run of the same session: the speed-ups, stated, not gated.
        old = self.write("b.json", doc(row(base.format("simd", "float", 1), 1.0, items=0.5e9),
                                       row(imp.format("", 2), 1.0, items=200.0)))
        lines = self.tool("targets", src, "--baseline", old).stdout.splitlines()
        self.assertIn("useful pairs/s / baseline (same session): 2.4", "\n".join(lines))
        self.assertIn("2 threads / baseline (same session): 1.25", "\n".join(lines))
        # Anderson's overhead per iteration over a relaxed one, as a fraction of the sweep inside
        # the relaxed row (per_sweep_ms, else the GradDiv row: 4 ms): (60 - 40) ms / 20 iterations
        # = 1 ms = 0.25 of 4 ms (met); 2 threads 1.5 ms = 0.375 of 4 ms (not met), 0.75 of 2 ms.
        src = self.write("a.json", doc(
            row(base.format("simd", "float", 1), 4.0, items=1.2e9),
            row(base.format("simd", "float", 2), 4.0, items=2.3e9),
            row(imp.format("", 1), 40.0, items=500.0),
            row(imp.format("solver:anderson/", 1), 60.0, items=333.0),
            row(imp.format("", 2), 40.0, items=500.0, per_sweep_ms=2.0),
            row(imp.format("solver:anderson/", 2), 70.0, items=285.0)))
        anderson = [ln for ln in self.tool("targets", src).stdout.splitlines() if "Anderson" in ln]
        self.assertEqual([ln.startswith("MET") for ln in anderson], [True, False])
        self.assertIn("0.75 (target <= 0.25)", anderson[1])

    def test_preconditioner_targets(self):
        tail = "/real:double/dim:2/hdx:2/n:100000/omp:1/real_time"
        src = self.write("s.json", doc(
            row("GradDiv/path:simd" + tail, 4.0, items=1e9),
            row("SchurSetup" + tail, 400.0, assembly_ms=8.0),
            row("SchurProduct" + tail, 8.0, bytes_per_second=20e9),
            row("Triad/real:double/omp:1/real_time", 10.0, bytes_per_second=30e9)))
        checked = [ln for ln in self.tool("targets", src).stdout.splitlines() if ln.startswith(("MET", "NOT MET"))]
        # the assembly: 8 ms = 2 sweeps (goal 1.5); the product 0.667 of the triad (goal 0.7)
        self.assertEqual(len(checked), 2)
        self.assertTrue(checked[0].startswith("NOT MET") and "assembly of G" in checked[0] and ": 2 (" in checked[0])
        self.assertTrue(checked[1].startswith("NOT MET") and "0.6667 (target >= 0.7)" in checked[1])


class SideBySideTest(ToolCase):
    def test_rounds_give_medians_and_the_base_is_set_against_the_new_sweep(self):
        imp = "ImpIterations/real:float/dim:2/nx:316/n:100000/k:20/{}omp:2/real_time"
        base = [self.write(f"b{r}.json", doc(row(imp.format(""), t))) for r, t in ((1, 30.0), (2, 32.0), (3, 40.0))]
        # the new build: iterations of 1.4, 1.5, 1.6 sweeps; its sweep with full lists 1.2 ms
        new = [self.write(f"n{r}.json", doc(row(imp.format(""), 28.0, iteration_in_sweeps=c, per_sweep_ms=1.0),
                                            row(imp.format("lists:full/"), 30.0, per_sweep_ms=1.2)))
               for r, c in ((1, 1.4), (2, 1.6), (3, 1.5))]
        p = self.tool("sidebyside", "--base", *base, "--new", *new, "--labels", "old", "new")
        self.assertEqual(p.returncode, 0, p.stderr)
        lines = p.stdout.splitlines()
        self.assertEqual(lines[0], "| target (N = 1e5) | goal | old | new | |")
        first = [ln for ln in lines if "bare sweep" in ln and "2 thr" in ln][0]
        # Both columns by one rule, the step's time over 20 sweeps of the new build in the same
        # round: base 30, 32, 40 ms / 20 / 1.2 ms (the lists of the whole skin, as the base build
        # has) = 1.25, 1.33, 1.67; new 28 ms / 20 / 1 ms = 1.4 in every round.
        self.assertIn("| <= 1.25 | 1.33 (1.25-1.67) | 1.4 | **not met** |", first)
        # Targets without their rows in the files are shown without values, never guessed.
        for ln in lines[2:]:
            if "bare sweep" not in ln:
                self.assertTrue(ln.endswith("| - | - |  |"), ln)
        self.assertEqual(self.tool("sidebyside", "--base", base[0], "--new", *new).returncode, 2)


class HelpersTest(unittest.TestCase):
    def test_parse_name(self):
        fam, f = bench.parse_name("GradDiv/path:simd/real:float/dim:3/hdx:1.3/n:100000/omp:2/real_time")
        self.assertEqual(fam, "GradDiv")
        self.assertEqual(f, {"path": "simd", "real": "float", "dim": "3", "hdx": "1.3", "n": "100000", "omp": "2"})

    def test_exact_filter_escapes(self):
        self.assertEqual(bench.exact_filter("A/hdx:1.3/x(y)"), r"^A/hdx:1\.3/x\(y\)$")

    def test_plain_name(self):
        self.assertEqual(bench.plain_name("A/omp:1/iterations:2/real_time"), "A/omp:1/real_time")

    def test_callgrind_total(self):
        with tempfile.NamedTemporaryFile("w", suffix=".out", delete=False) as f:
            f.write("version: 1\ncreator: callgrind-3.19.0\nevents: Ir\nsummary: 1234\n\nfn=main\n1 1234\ntotals: 1234\n")
        try:
            self.assertEqual(bench.callgrind_total(f.name), 1234)
        finally:
            os.remove(f.name)


if __name__ == "__main__":
    unittest.main()
