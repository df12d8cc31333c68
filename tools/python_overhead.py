#!/usr/bin/python3
"""The cost of calling grad_div from Python against calling it from C++, on the same particles.

    tools/python_overhead.py run [--out docs/python_overhead.csv]    # measure (interleaved rounds)
    tools/python_overhead.py readme [--write]                         # docs/python.md's table from the CSV

Each case (a jittered 2D lattice, h = 2 dx, skin 0.25 h, every thread OpenMP gives) is written to
a file; build/python/grad_div_reference sorts it and times impsph::grad_div in C++, and this
script sorts the same particles with impsph.CellList and times impsph.grad_div on them, with
out= arrays (the same work) and without (the outputs allocated each call). Both check their
inputs fully (InputCheck::full, the default). Rounds alternate C++ and Python; a row gives the
median over rounds of each round's median call, and the range of the round medians.
"""
import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CSV = os.path.join(ROOT, "docs", "python_overhead.csv")
BEGIN, END = "<!-- python-overhead:begin -->", "<!-- python-overhead:end -->"
FIELDS = ["dim", "dtype", "n", "threads", "calls", "rounds", "cpp_us", "cpp_us_min", "cpp_us_max", "python_us",
          "python_us_min", "python_us_max", "python_alloc_us", "overhead_pct", "simd_arch"]


def lattice(nx, dtype, seed=7):
    """A jittered nx x nx lattice in the unit square (the benchmarks' set-up), fields of unit size."""
    rng = np.random.default_rng(seed)
    dx = 1.0 / nx
    g = (np.arange(nx) + 0.5) * dx
    X, Y = np.meshgrid(g, g, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()]) + (rng.random((nx * nx, 2)) - 0.5) * 0.2 * dx
    u = rng.standard_normal((nx * nx, 2))
    vol = np.full(nx * nx, dx * dx)
    p = rng.standard_normal(nx * nx)
    return (np.asfortranarray(x, dtype=dtype), np.asfortranarray(u, dtype=dtype), vol.astype(dtype),
            p.astype(dtype), 2 * dx)


def cpp_round(reference, case, calls, workdir):
    x, u, vol, p, h = case
    n = len(p)
    fin, fout = os.path.join(workdir, "in.bin"), os.path.join(workdir, "out.bin")
    np.concatenate([x.ravel(order="F"), u.ravel(order="F"), vol, p]).astype(x.dtype).tofile(fin)
    real = "f" if x.dtype == np.float32 else "d"
    r = subprocess.run([reference, "2", real, str(n), str(n), repr(h), repr(0.25 * h), "open", "0", "1", "simd", fin,
                        fout, str(calls)], capture_output=True, text=True, check=True)
    ns = [int(v) for v in r.stdout.split()]
    out = np.fromfile(fout, dtype=x.dtype)
    return statistics.median(ns) / 1e3, out[(2 * 2 + 2) * n:]


def python_round(impsph, case, calls):
    x, u, vol, p, h = (a.copy(order="F") if isinstance(a, np.ndarray) else a for a in case)
    cells = impsph.CellList(2 * h, dim=2, dtype=x.dtype, skin=0.25 * h)
    cells.sort(x, u=u, vol=vol, p=p)
    grad, div = impsph.grad_div(cells, x, u, vol, p, h=h)  # builds the cell list's pair lists, as the C++ side
    out = (grad, div)
    timed, alloc = [], []
    clock = time.perf_counter_ns
    for _ in range(calls):
        t0 = clock()
        impsph.grad_div(cells, x, u, vol, p, h=h, out=out)
        t1 = clock()
        impsph.grad_div(cells, x, u, vol, p, h=h)
        t2 = clock()
        timed.append(t1 - t0)
        alloc.append(t2 - t1)
    result = np.concatenate([grad.ravel(order="F"), div])
    return statistics.median(timed) / 1e3, statistics.median(alloc) / 1e3, result


def run(args):
    sys.path.insert(0, args.module_dir)
    import impsph

    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        for nx in args.nx:
            for dtype in args.dtypes:
                case = lattice(nx, np.dtype(dtype))
                n = nx * nx
                calls = args.calls or max(50, min(5000, int(2e6 / n)))
                cpp, py, py_alloc = [], [], []
                for _ in range(args.rounds):
                    c, c_out = cpp_round(args.reference, case, calls, workdir)
                    t, ta, p_out = python_round(impsph, case, calls)
                    if c_out.tobytes() != p_out.tobytes():
                        sys.exit(f"python_overhead: N = {n} {dtype}: Python and C++ results differ")
                    cpp.append(c)
                    py.append(t)
                    py_alloc.append(ta)
                c_med, p_med = statistics.median(cpp), statistics.median(py)
                rows.append(dict(dim=2, dtype=dtype, n=n, threads=os.environ.get("OMP_NUM_THREADS", str(os.cpu_count())),
                                 calls=calls, rounds=args.rounds, cpp_us=f"{c_med:.2f}", cpp_us_min=f"{min(cpp):.2f}",
                                 cpp_us_max=f"{max(cpp):.2f}", python_us=f"{p_med:.2f}",
                                 python_us_min=f"{min(py):.2f}", python_us_max=f"{max(py):.2f}",
                                 python_alloc_us=f"{statistics.median(py_alloc):.2f}",
                                 overhead_pct=f"{100 * (p_med / c_med - 1):.1f}", simd_arch=impsph.simd_arch()))
                print(", ".join(f"{k} {v}" for k, v in rows[-1].items()), file=sys.stderr)
    with open(args.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)


def read(path=CSV):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def readme_table(rows):
    lines = ["| N | dtype | C++ call (us) | Python call, out= (us) | Python - C++ | Python call, allocating (us) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {int(r['n']):,} | {r['dtype']} | {r['cpp_us']} ({r['cpp_us_min']}-{r['cpp_us_max']}) | "
                     f"{r['python_us']} ({r['python_us_min']}-{r['python_us_max']}) | {r['overhead_pct']} % | "
                     f"{r['python_alloc_us']} |")
    return "\n".join(lines) + "\n"


def readme(args):
    table = readme_table(read(args.csv))
    if not args.write:
        sys.stdout.write(table)
        return
    path = os.path.join(ROOT, "docs", "python.md")
    text = open(path).read()
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    with open(path, "w") as f:
        f.write(text[:a] + "\n" + table + text[b:])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="measure and write the CSV")
    r.add_argument("--out", default=CSV)
    r.add_argument("--nx", type=lambda s: [int(v) for v in s.split(",")], default=[10, 316],
                   help="lattice sides (N = nx^2), default 10,316")
    r.add_argument("--dtypes", type=lambda s: s.split(","), default=["float32", "float64"])
    r.add_argument("--rounds", type=int, default=5)
    r.add_argument("--calls", type=int, default=0, help="timed calls a round (default: about 2e6 / N)")
    r.add_argument("--module-dir", default=os.path.join(ROOT, "build", "python"))
    r.add_argument("--reference", default=os.path.join(ROOT, "build", "python", "grad_div_reference"))
    r.set_defaults(func=run)
    m = sub.add_parser("readme", help="docs/python.md's table from the CSV")
    m.add_argument("--csv", default=CSV)
    m.add_argument("--write", action="store_true", help="replace the table in docs/python.md")
    m.set_defaults(func=readme)
    args = ap.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
