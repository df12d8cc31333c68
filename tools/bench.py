#!/usr/bin/python3
"""impsph benchmarks: run the suite, gate on regressions, count instructions, plot.

  bench.py run --out FILE.json [--filter REGEX] [--repetitions N] [--bench BINARY] [-- ARGS...]
  bench.py compare BASELINE.json NEW.json [--threshold 0.10] [--metric real_time|cpu_time|items_per_second|instructions]
  bench.py instructions --out FILE.json [--filter REGEX] [--iterations N] [--bench BINARY]
  bench.py gate [--baseline FILE.json] [--threshold 0.01] [--out FILE.json] [--update]
                                   instruction counts of a fixed set (the sweep per SIMD arch, IMP,
                                   Anderson, preconditioned) against a committed baseline
  bench.py plot FILE.json --out DIR
  bench.py targets FILE.json [--baseline BASE.json]   the performance targets, met or not,
                                   fractions of the PeakFma rows, speed-ups over a baseline run

compare exits 0 if no benchmark present in both files got worse by more than the threshold, 1 if
one did, 2 on bad input (missing or malformed file, no common benchmark). gate exits 0 when every
baseline benchmark was measured within the threshold, 1 otherwise, 2 on bad input; --update
writes the measurement as the new baseline. See bench/README.md.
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


def cmd_gate(a):
    base, rows, failures = None, [], []
    if not os.path.exists(a.baseline) and not a.update:
        raise bench.BenchError(f"{a.baseline}: no such file (take one with `{bench.GATE_UPDATE_COMMAND}`)")
    if os.path.exists(a.baseline):
        base = bench.load_results(a.baseline)
    if a.measurement:
        new = bench.load_results(a.measurement)
    else:
        new = bench.gate_measure(a.bench, a.per_arch, a.once, a.iterations, a.jobs)
    if a.out:
        bench.write_json_atomic(a.out, new)
    if base is not None:
        rows, failures = bench.gate_check(base, new, a.threshold)
        if rows:
            print(bench.format_table(rows, "instructions", a.threshold))
    if a.update:
        bench.write_json_atomic(a.baseline, new)
        print(f"baseline re-taken: {len(new['benchmarks'])} benchmarks -> {a.baseline}")
        return bench.OK
    if failures:
        print(f"FAIL: the instruction-count gate ({100 * a.threshold:g}% against {a.baseline}):")
        for message in failures:
            print(f"  {message}")
        print(f"If the change is meant to cost more, re-take the baseline with `{bench.GATE_UPDATE_COMMAND}` "
              "and commit it with the change.")
        return bench.REGRESSION
    print(f"OK: {len(rows)} benchmarks within {100 * a.threshold:g}% of the baseline's instruction counts")
    return bench.OK


def cmd_targets(a):
    results = bench.targets(bench.load_results(a.file), bench.load_results(a.baseline) if a.baseline else None)
    if not results:
        raise bench.BenchError(f"{a.file}: none of the benchmarks the targets need")
    print(bench.format_targets(results))
    return bench.OK


def cmd_sidebyside(a):
    rows = bench.side_by_side([bench.load_results(f) for f in a.base], [bench.load_results(f) for f in a.new])
    print(bench.format_side_by_side(rows, tuple(a.labels)))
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

    g = sub.add_parser("gate", help="the CI gate: instruction counts of a fixed set against a baseline")
    g.add_argument("--baseline", default=bench.GATE_BASELINE, help="baseline JSON (default %(default)s)")
    g.add_argument("--threshold", type=float, default=bench.GATE_THRESHOLD,
                   help="allowed relative increase of a count (default %(default)s)")
    g.add_argument("--update", action="store_true", help="write the measurement as the new baseline")
    g.add_argument("--out", help="also write the measurement here")
    g.add_argument("--measurement", help="check this instruction-count JSON instead of measuring")
    g.add_argument("--per-arch", default=bench.GATE_PER_ARCH,
                   help="benchmarks counted on every SIMD arch valgrind runs (regex; default the sweeps)")
    g.add_argument("--once", default=bench.GATE_ONCE,
                   help="benchmarks counted on the first of them (regex; default IMP, Anderson, preconditioned)")
    g.add_argument("--iterations", type=int, default=1, help="fixed iterations per benchmark (default 1)")
    g.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="callgrind runs at a time (default %(default)s; counts do not depend on it)")
    g.add_argument("--bench", default=bench.default_binary(), help="impsph_bench binary (default %(default)s)")
    g.set_defaults(fn=cmd_gate)

    pl = sub.add_parser("plot", help="PNG charts of a result file")
    pl.add_argument("file")
    pl.add_argument("--out", required=True, help="output directory")
    pl.set_defaults(fn=cmd_plot)

    t = sub.add_parser("targets", help="check one result file against the issue's performance targets")
    t.add_argument("file")
    t.add_argument("--baseline", help="a run of the baseline build from the same session: speed-ups over it")
    t.set_defaults(fn=cmd_targets)

    sb = sub.add_parser("sidebyside", help="the targets over interleaved rounds of a base and a new build (markdown)")
    sb.add_argument("--base", nargs="+", required=True, help="the base build's result files, one a round")
    sb.add_argument("--new", nargs="+", required=True, help="the new build's, in the same order")
    sb.add_argument("--labels", nargs=2, default=["base", "now"], metavar=("BASE", "NEW"), help="column titles")
    sb.set_defaults(fn=cmd_sidebyside)

    a = p.parse_args(argv)
    try:
        return a.fn(a)
    except bench.BenchError as e:
        print(f"bench.py {a.command}: {e}", file=sys.stderr)
        return bench.BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
