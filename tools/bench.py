#!/usr/bin/python3
"""impsph benchmarks: run the suite, gate on regressions, count instructions, plot.

  bench.py run --out FILE.json [--filter REGEX] [--repetitions N] [--bench BINARY] [-- ARGS...]
  bench.py compare BASELINE.json NEW.json [--threshold 0.10] [--metric real_time|cpu_time|items_per_second|instructions]
  bench.py instructions --out FILE.json [--filter REGEX] [--iterations N] [--bench BINARY]
  bench.py plot FILE.json --out DIR
  bench.py targets FILE.json [--baseline BASE.json]   the performance targets, met or not,
                                   fractions of the PeakFma rows, speed-ups over a baseline run

compare exits 0 if no benchmark present in both files got worse by more than the threshold, 1 if
one did, 2 on bad input (missing or malformed file, no common benchmark). See bench/README.md.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from impsph_tools import bench  # noqa: E402


def cmd_run(a):
    doc = bench.run(a.bench, a.out, a.filter, a.repetitions, a.args)
    print(f"{len(doc['benchmarks'])} results -> {a.out}")
    return bench.OK


def cmd_compare(a):
    base = bench.load_results(a.baseline)
    new = bench.load_results(a.new)
    rows, regressions = bench.compare(base, new, a.metric, a.threshold)
    print(bench.format_table(rows, a.metric, a.threshold))
    only = sorted(set(bench.representative_rows(base)) ^ set(bench.representative_rows(new)))
    if only:
        print(f"{len(only)} benchmark(s) in only one of the files, not compared")
    if regressions:
        print(f"FAIL: {len(regressions)} benchmark(s) worse by more than {100 * a.threshold:.0f}%:")
        for name in regressions:
            print(f"  {name}")
        return bench.REGRESSION
    print("OK: no regression beyond the threshold")
    return bench.OK


def cmd_instructions(a):
    doc = bench.instructions(a.bench, a.out, a.filter, a.iterations, a.simd)
    for row in doc["benchmarks"]:
        print(f"{row['name']}: {row['instructions']:.6g} instructions / iteration")
    print(f"{len(doc['benchmarks'])} results -> {a.out}")
    return bench.OK


def cmd_targets(a):
    results = bench.targets(bench.load_results(a.file), bench.load_results(a.baseline) if a.baseline else None)
    if not results:
        raise bench.BenchError(f"{a.file}: none of the benchmarks the targets need")
    print(bench.format_targets(results))
    return bench.OK


def cmd_plot(a):
    for path in bench.plot(bench.load_results(a.file), a.out):
        print(path)
    return bench.OK


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run impsph_bench with JSON output and the machine context")
    r.add_argument("--out", required=True, help="result JSON file")
    r.add_argument("--filter", help="benchmark name regex (--benchmark_filter)")
    r.add_argument("--repetitions", type=int, default=1, help="repetitions; compare then uses the medians")
    r.add_argument("--bench", default=bench.default_binary(), help="impsph_bench binary (default %(default)s)")
    r.add_argument("args", nargs="*", help="further impsph_bench flags, after --")
    r.set_defaults(fn=cmd_run)

    c = sub.add_parser("compare", help="compare two result files; exit 1 on a regression")
    c.add_argument("baseline")
    c.add_argument("new")
    c.add_argument("--threshold", type=float, default=0.10, help="allowed relative slow-down (default 0.10)")
    c.add_argument("--metric", default="real_time",
                   help="real_time, cpu_time, instructions (larger is worse), items_per_second or any "
                        "other throughput counter (smaller is worse); default real_time")
    c.set_defaults(fn=cmd_compare)

    i = sub.add_parser("instructions", help="instruction counts under callgrind (deterministic CI gate)")
    i.add_argument("--out", required=True, help="result JSON file")
    i.add_argument("--filter", help=f"benchmark name regex (default {bench.DEFAULT_INSTRUCTION_FILTER!r})")
    i.add_argument("--iterations", type=int, default=2, help="fixed iterations per benchmark (default 2)")
    i.add_argument("--simd", help="IMPSPH_SIMD for the runs (valgrind has no AVX-512: the best it "
                                  "offers, avx2+fma here, is used by default)")
    i.add_argument("--bench", default=bench.default_binary(), help="impsph_bench binary (default %(default)s)")
    i.set_defaults(fn=cmd_instructions)

    pl = sub.add_parser("plot", help="PNG charts of a result file")
    pl.add_argument("file")
    pl.add_argument("--out", required=True, help="output directory")
    pl.set_defaults(fn=cmd_plot)

    t = sub.add_parser("targets", help="check one result file against the issue's performance targets")
    t.add_argument("file")
    t.add_argument("--baseline", help="a run of the baseline build from the same session: speed-ups over it")
    t.set_defaults(fn=cmd_targets)

    a = p.parse_args(argv)
    try:
        return a.fn(a)
    except bench.BenchError as e:
        print(f"bench.py {a.command}: {e}", file=sys.stderr)
        return bench.BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
