#!/usr/bin/python3
"""The implicit step with and without the acoustic Schur-complement preconditioner.

  tools/precond_study.py [--impsph BUILD/driver/impsph] [--out docs/precond.csv] [--threads 2]
                         [--cases NAME,...] [--readme docs/results.md]

Runs the driver one case at a time (fixed steps, tolerance 1e-8, OMP_WAIT_POLICY=PASSIVE) and writes
one CSV row per run with its work and accuracy: the normal impact at Ma 0.01 (nx 100, positions held
at the step start) across CFL numbers, unpreconditioned and preconditioned; the Taylor-Green vortex
at Ma 0.01 and 0.001 (positions held) against RK4, in the window where the pressure-only vortex
holds (t U/L = 0.05 and 0.01), with positions held and at the mid point ("tg_mid_ma..."); the
preconditioned iterations at nx 64, 128 and 256; mid-point positions on the normal impact at
Ma 0.01 and 0.1 (3 steps each, the default 50 iterations); and adaptive steps with --dt-goal
largest and cheapest (case "control"). --cases runs only the cases named and replaces their rows
in --out, keeping the others.
With --readme, the table (docs/results.md) between the markers <!-- precond:begin --> and
<!-- precond:end --> is rewritten from the CSV (tests/tools/test_precond_numbers.py checks that the
table is the one this renders from docs/precond.csv). About 10 minutes on 2 cores.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIELDS = ["case", "scene", "mach", "nx", "positions", "scheme", "solver", "preconditioner", "cfl", "t_end", "steps",
          "status", "unconverged_steps", "sweeps", "krylov_iterations", "preconditioner_applies", "multigrid_setups",
          "iters_per_step", "krylov_per_step", "wall_s", "preconditioner_share", "work_per_t_c0", "drift_state",
          "u_l2", "dt_control", "dt_goal", "cfl_mean", "rejected_steps", "dt_reason"]


def cases():
    impact = dict(scene="normal-impact", mach=0.01, nx=100, positions="start", t_end=3)
    for cfl in (2.5, 5, 10):
        yield dict(impact, case="impact", scheme="imp-geometric", solver="anderson", preconditioner="none", cfl=cfl)
    yield dict(impact, case="impact", scheme="imp-geometric", solver="newton", preconditioner="none", cfl=10)
    for cfl in (10, 25, 50, 100):
        yield dict(impact, case="impact", scheme="imp-geometric", solver="newton", preconditioner="schur", cfl=cfl)
    for cfl in (10, 50, 100):
        yield dict(impact, case="impact", scheme="imp-geometric", solver="anderson", preconditioner="schur", cfl=cfl)
    # Taylor-Green: t U/L = 0.05 at Ma 0.01 and 0.01 at Ma 0.001, in units of L / c0.
    for mach, t_end, cfls in ((0.01, 5, (50, 100)), (0.001, 10, (100, 400))):
        tg = dict(scene="taylor-green", mach=mach, nx=256, positions="start", t_end=t_end, case=f"tg_ma{mach:g}")
        for cfl in (1, 2, 2.5, 2.8):  # RK4 up to its stability limit (about 2.8 on the lattice)
            yield dict(tg, scheme="rk4", solver="", preconditioner="none", cfl=cfl, positions="")
        yield dict(tg, scheme="imp-geometric", solver="anderson", preconditioner="none", cfl=2.5)
        for cfl in cfls:
            yield dict(tg, scheme="imp-geometric", solver="newton", preconditioner="schur", cfl=cfl)
        for cfl in cfls:  # mid-point positions: the position coupling grows like CFL^2 Ma^2 / 4 here
            yield dict(tg, case=f"tg_mid_ma{mach:g}", scheme="imp-geometric", solver="newton", preconditioner="schur",
                       cfl=cfl, positions="mid")
    for nx in (64, 128, 256):
        yield dict(case="n_independence", scene="taylor-green", mach=0.01, nx=nx, positions="start", t_end=0, steps=3,
                   scheme="imp-geometric", solver="newton", preconditioner="schur", cfl=50)
    for mach in (0.01, 0.1):
        for cfl in (5, 10, 25, 50):
            yield dict(case=f"mid_ma{mach:g}", scene="normal-impact", mach=mach, nx=100, positions="mid", t_end=0,
                       steps=3, scheme="imp-geometric", solver="newton", preconditioner="schur", cfl=cfl)
    # Adaptive steps: where each goal settles from a requested CFL, and what it costs.
    control = dict(case="control", scheme="imp-geometric", positions="start", dt_control="adaptive")
    for goal in ("largest", "cheapest"):
        yield dict(control, scene="normal-impact", mach=0.01, nx=100, t_end=30, solver="newton", preconditioner="schur",
                   cfl=100, dt_goal=goal)
        yield dict(control, scene="normal-impact", mach=0.01, nx=100, t_end=30, solver="anderson", preconditioner="none",
                   cfl=10, dt_goal=goal)
        yield dict(control, scene="taylor-green", mach=0.01, nx=64, t_end=5, solver="newton", preconditioner="schur",
                   cfl=100, dt_goal=goal)


def run(impsph, c, threads, work):
    args = [impsph, "run", c["scene"], "--nx", str(c["nx"]), "--mach", str(c["mach"]), "--cfl", str(c["cfl"]),
            "--dt-control", c.get("dt_control", "fixed"), "--scheme", c["scheme"], "--threads", str(threads), "--quiet",
            "--out", work, "--overwrite"]
    if c.get("dt_goal"):
        args += ["--dt-goal", c["dt_goal"]]
    args += ["--steps", str(c["steps"])] if c.get("steps") else ["--t-end", str(c["t_end"])]
    if c["scheme"] != "rk4":
        args += ["--solver", c["solver"], "--preconditioner", c["preconditioner"], "--positions", c["positions"],
                 "--tol", "1e-8"]
        if c["preconditioner"] == "none" and c.get("steps") is None and c.get("dt_control") != "adaptive":
            args += ["--max-iters", "5000"]
    env = dict(os.environ, OMP_WAIT_POLICY="PASSIVE")
    subprocess.run(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    with open(os.path.join(work, "summary.json")) as f:
        s = json.load(f)
    u_l2 = ""
    err = os.path.join(work, "error.csv")
    if os.path.exists(err):
        with open(err) as f:
            rows = list(csv.DictReader(f))
        u_l2 = rows[-1]["u_l2"] if rows else ""
    steps = max(1, s["steps"])
    row = dict(c)
    row.update(steps=s["steps"], status=s["status"], unconverged_steps=s["unconverged_steps"], sweeps=s["sweeps"],
               krylov_iterations=s.get("krylov_iterations", 0), preconditioner_applies=s.get("preconditioner_applies", 0),
               multigrid_setups=s.get("multigrid_setups", 0), iters_per_step=f"{s['iters_mean']:.3g}",
               krylov_per_step=f"{s.get('krylov_iterations', 0) / steps:.3g}", wall_s=f"{s['wall_s']:.3f}",
               preconditioner_share=f"{s.get('preconditioner_share', 0):.3f}",
               work_per_t_c0=f"{s.get('work_per_t_c0', 0):.1f}", drift_state=f"{s['drift_state']:.2e}", u_l2=u_l2,
               dt_control=c.get("dt_control", "fixed"), dt_goal=c.get("dt_goal", ""), cfl_mean=f"{s['cfl_mean']:.3g}",
               rejected_steps=s["rejected_steps"], dt_reason=s.get("dt_reason", ""))
    return row


def read(path):
    with open(path) as f:
        return [r for r in csv.DictReader(f)]


def readme_table(rows):
    """The README's table: the normal impact's wall time per run against the best unpreconditioned."""
    impact = [r for r in rows if r["case"] == "impact"]
    best = min((r for r in impact if r["preconditioner"] == "none"), key=lambda r: float(r["wall_s"]))
    lines = ["| solver | CFL | steps | sweeps | preconditioner applications | wall (s) | vs best unpreconditioned |",
             "|---|---|---|---|---|---|---|"]
    for r in impact:
        ratio = float(best["wall_s"]) / float(r["wall_s"])
        lines.append(f"| {r['solver']}, {r['preconditioner']} | {r['cfl']} | {r['steps']} | {r['sweeps']} | "
                     f"{r['preconditioner_applies']} | {r['wall_s']} | {ratio:.2f}x |")
    return "\n".join(lines)


BEGIN, END = "<!-- precond:begin -->", "<!-- precond:end -->"


def rewrite_readme(path, rows):
    with open(path) as f:
        text = f.read()
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    with open(path, "w") as f:
        f.write(text[:a] + "\n" + readme_table(rows) + "\n" + text[b:])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--impsph", default=os.path.join(ROOT, "build", "driver", "impsph"))
    p.add_argument("--out", default=os.path.join(ROOT, "docs", "precond.csv"))
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--cases", help="only these cases (comma-separated), their rows replaced in --out")
    p.add_argument("--readme", help="rewrite this README's table from --out (no runs)")
    a = p.parse_args()
    if a.readme:
        rewrite_readme(a.readme, read(a.out))
        return 0
    only = set(a.cases.split(",")) if a.cases else None
    known = {c["case"] for c in cases()}
    if only and not only <= known:
        print(f"precond_study.py: unknown case(s) {', '.join(sorted(only - known))} (known: {', '.join(sorted(known))})",
              file=sys.stderr)
        return 2
    new = []
    with tempfile.TemporaryDirectory() as tmp:
        for c in cases():
            if only and c["case"] not in only:
                continue
            row = run(a.impsph, c, a.threads, os.path.join(tmp, "run"))
            print(",".join(str(row.get(k, "")) for k in FIELDS), flush=True)
            new.append(row)
    rows = new
    if only:  # the other cases' rows as they were, in the cases' order
        kept = [r for r in read(a.out) if r["case"] not in only] if os.path.exists(a.out) else []
        order = list(dict.fromkeys(c["case"] for c in cases()))
        rows = sorted(kept + new, key=lambda r: order.index(r["case"]))
    with open(a.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
