#!/usr/bin/python3
"""The instruction-count gate's verdict (tools/bench.py gate --measurement) on synthetic baselines
and measurements: no benchmark is run."""
import json
import os
import unittest

from test_bench_tool import ToolCase, bench, doc, row

SWEEP = "GradDiv/path:simd/real:float/dim:2/hdx:2/n:10000/omp:1/real_time/arch:avx2+fma"
IMP = "ImpIterations/real:float/dim:2/nx:100/n:10000/k:20/omp:1/real_time/arch:avx2+fma"


def counts(**instructions):
    """A gate file: one row a benchmark, with its instructions per iteration."""
    names = {"sweep": SWEEP, "imp": IMP}
    return doc(*[row(names[k], 1.0, instructions=v) for k, v in instructions.items()])


class GateTest(ToolCase):
    def gate(self, base, new, *args):
        return self.tool("gate", "--baseline", self.write("base.json", base),
                         "--measurement", self.write("new.json", new), *args)

    def test_half_a_percent_more_passes(self):
        p = self.gate(counts(sweep=4.0e6, imp=1.0e8), counts(sweep=4.02e6, imp=1.0e8))
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn("OK: 2 benchmarks within 1%", p.stdout)

    def test_two_percent_more_fails(self):
        p = self.gate(counts(sweep=4.0e6, imp=1.0e8), counts(sweep=4.08e6, imp=1.0e8))
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        failed = p.stdout.split("FAIL")[1]
        self.assertIn(f"{SWEEP}: more than 1% more instructions", failed)
        self.assertNotIn(IMP, failed)
        self.assertIn("tools/bench.py gate --update", failed)

    def test_fewer_instructions_pass(self):
        self.assertEqual(self.gate(counts(sweep=4.0e6), counts(sweep=3.0e6)).returncode, 0)

    def test_threshold_option(self):
        base, new = counts(sweep=4.0e6), counts(sweep=4.08e6)
        self.assertEqual(self.gate(base, new, "--threshold", "0.03").returncode, 0)
        self.assertEqual(self.gate(base, new, "--threshold", "0.001").returncode, 1)

    def test_missing_benchmark_fails_with_its_name(self):
        p = self.gate(counts(sweep=4.0e6, imp=1.0e8), counts(sweep=4.0e6))
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        self.assertIn(f"{IMP}: in the baseline but not measured", p.stdout)

    def test_nothing_in_common_fails_naming_both_sides(self):
        p = self.gate(counts(sweep=4.0e6), counts(imp=1.0e8))
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        self.assertIn(f"{SWEEP}: in the baseline but not measured", p.stdout)
        self.assertIn(f"{IMP}: measured but not in the baseline", p.stdout)

    def test_unbaselined_benchmark_fails(self):
        p = self.gate(counts(sweep=4.0e6), counts(sweep=4.0e6, imp=1.0e8))
        self.assertEqual(p.returncode, 1)
        self.assertIn(f"{IMP}: measured but not in the baseline", p.stdout)

    def test_row_without_count_fails(self):
        p = self.gate(counts(sweep=4.0e6), doc(row(SWEEP, 1.0)))
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        self.assertIn(f"{SWEEP}: no instruction count in the measurement", p.stdout)

    def test_update_writes_the_baseline_it_then_passes(self):
        base = os.path.join(self.dir, "baseline.json")
        new = self.write("new.json", counts(sweep=4.08e6, imp=1.0e8))
        p = self.tool("gate", "--baseline", base, "--measurement", new, "--update")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        with open(base) as f:
            self.assertEqual([r["name"] for r in json.load(f)["benchmarks"]], [SWEEP, IMP])
        self.assertEqual(self.tool("gate", "--baseline", base, "--measurement", new).returncode, 0)

    def test_bad_input_exits_2(self):
        good = self.write("g.json", counts(sweep=4.0e6))
        broken = self.write("x.json", "{not json")
        missing = os.path.join(self.dir, "missing.json")
        p = self.tool("gate", "--baseline", missing, "--measurement", good)
        self.assertEqual(p.returncode, 2)
        self.assertIn("tools/bench.py gate --update", p.stderr)
        for args in (["--baseline", good, "--measurement", broken],
                     ["--baseline", broken, "--measurement", good],
                     ["--baseline", good, "--measurement", good, "--threshold", "-0.1"]):
            p = self.tool("gate", *args)
            self.assertEqual(p.returncode, 2, (args, p.stdout, p.stderr))

    def test_check_is_the_same_in_python(self):
        rows, failures = bench.gate_check(counts(sweep=4.0e6), counts(sweep=4.02e6))
        self.assertEqual(failures, [])
        self.assertAlmostEqual(rows[0][3], 0.005)

    def test_gate_names_carry_the_arch(self):
        self.assertEqual(bench.arch_name("A/omp:1/real_time", "sse2"), "A/omp:1/real_time/arch:sse2")


if __name__ == "__main__":
    unittest.main()
