#!/usr/bin/python3
"""impsph studies: run the driver and chart the results.

  study.py impact    --out DIR [--full]   the paper's Fig. 1 and Fig. 2 (old vs new IMP, CFL 10)
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from impsph_tools import impact, runs  # noqa: E402


def matplotlib_pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def cmd_impact(a):
    os.makedirs(a.out, exist_ok=True)
    nx = a.nx or (200 if a.full else 60)
    results = impact.run_impact(a.impsph, a.out, nx=nx, cfl=a.cfl, iters=a.iters, alpha=a.alpha, mach=a.mach,
                                hdx=a.hdx)
    for scheme, (_, code, s) in results.items():
        print(f"{scheme}: status {s['status']}, steps {s['steps']}, state drift {s['drift_state']:+.3e}, "
              f"integrated drift {s['drift_int']:+.3e}, max |E - E_int|/E0 {s['max_state_vs_int']:.3e}, "
              f"worst residual {s['residual_worst']:.2e}, {s['wall_s']:.1f} s")
    files = impact.plot_impact(results, a.out, matplotlib_pyplot())
    for f in files:
        print("wrote", f)
    return 0 if all(code == 0 for _, code, _ in results.values()) else 3


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--impsph", default=runs.default_binary(), help="the impsph binary")
    sub = p.add_subparsers(dest="study", required=True)
    s = sub.add_parser("impact", help="Fig. 1 and Fig. 2 of the paper")
    s.add_argument("--out", required=True)
    s.add_argument("--full", action="store_true", help="paper-scale resolution")
    s.add_argument("--nx", type=int, default=0, help="override the resolution")
    s.add_argument("--cfl", type=float, default=10.0)
    s.add_argument("--iters", type=int, default=1600)
    s.add_argument("--alpha", type=float, default=0.99)
    s.add_argument("--mach", type=float, default=0.1)
    s.add_argument("--hdx", type=float, default=2.0)
    s.set_defaults(func=cmd_impact)
    a = p.parse_args(argv)
    if not os.path.exists(a.impsph):
        p.error(f"impsph binary not found at {a.impsph} (build first, or pass --impsph)")
    return a.func(a)


if __name__ == "__main__":
    sys.exit(main())
