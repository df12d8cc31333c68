"""Cost per simulated time: the driver's defaults (adaptive steps, Anderson) against the paper's relaxation
(a fixed step, 1600 iterations, alpha 0.99) at requested CFL 10, mid-point positions, on the normal impact.

Adaptive runs take steps of different sizes, so the cost is counted per unit t c0: sweeps (every
evaluation of the SPH rates, rejected attempts included) and wall time, each over the simulated time."""
import os

from . import batch, runs

CSV_HEADER = ["nx", "particles", "solver", "t_c0", "steps", "cfl_mean", "rejected_steps", "unconverged_steps",
              "sweeps", "sweeps_per_t_c0", "wall_s", "wall_per_t_c0", "max_state_drift", "threads"]

SOLVERS = {
    "defaults": [],
    "relax-1600": ["--solver", "relax", "--relax", "fixed", "--alpha", "0.99", "--max-iters", "1600",
                   "--dt-control", "fixed"],
}


def command(nx, cfl, t_end, threads, solver):
    return ["--nx", nx, "--cfl", cfl, "--mach", batch.MACH, "--t-end", t_end, "--threads", threads, *SOLVERS[solver]]


def run_all(binary, out, sizes, cfl, threads, log=print):
    """sizes: [(nx, t_end)]; every solver at every size, one after the other (timings are not shared)."""
    rows = []
    for nx, t_end in sizes:
        for solver in SOLVERS:
            d = os.path.join(out, "runs", f"nx{nx}_{solver}")
            code, s = runs.run(binary, d, command(nx, cfl, t_end, threads, solver))
            drift = runs.max_state_drift(d)
            t = s["t_c0"]
            rows.append({"nx": nx, "particles": s["particles"], "solver": solver, "t_c0": t, "steps": s["steps"],
                         "cfl_mean": s["cfl_mean"], "rejected_steps": s["rejected_steps"],
                         "unconverged_steps": s["unconverged_steps"], "sweeps": s["sweeps"],
                         "sweeps_per_t_c0": s["sweeps"] / t, "wall_s": s["wall_s"], "wall_per_t_c0": s["wall_s"] / t,
                         "max_state_drift": drift, "threads": threads})
            log(f"nx {nx} {solver}: exit {code}, {s['sweeps']} sweeps, {s['wall_s']:.1f} s, drift {drift:.2e}")
    return rows


def report(rows, binary_cmd, cfl, header):
    """Markdown: per size, both solvers with the ratios, and the commands."""
    lines = [header, "", __doc__.strip(), "",
             "| N | solver | steps (mean CFL) | sweeps / t c0 | wall s / t c0 | max abs(E - E0) / E0 | unconverged |",
             "|---|---|---|---|---|---|---|"]
    for nx in dict.fromkeys(r["nx"] for r in rows):
        mine = {r["solver"]: r for r in rows if r["nx"] == nx}
        for solver, r in mine.items():
            lines.append(f"| {r['particles']} | {solver} | {r['steps']} ({r['cfl_mean']:.3g}) | "
                         f"{r['sweeps_per_t_c0']:.0f} | {r['wall_per_t_c0']:.2f} | {r['max_state_drift']:.1e} | "
                         f"{r['unconverged_steps']} of {r['steps']} |")
        if {"defaults", "relax-1600"} <= set(mine):
            d, p = mine["defaults"], mine["relax-1600"]
            lines.append(f"| | ratio relax / defaults | | {p['sweeps_per_t_c0'] / d['sweeps_per_t_c0']:.1f}x | "
                         f"{p['wall_per_t_c0'] / d['wall_per_t_c0']:.1f}x | "
                         f"{p['max_state_drift'] / max(d['max_state_drift'], 1e-300):.1e}x | |")
    lines += ["", "Commands (each to its own `--out`):", ""]
    for nx, t_end, threads in dict.fromkeys((r["nx"], r["t_c0"], r["threads"]) for r in rows):
        for solver in SOLVERS:
            args = " ".join(str(a) for a in command(nx, cfl, f"{t_end:g}", threads, solver))
            lines.append(f"    {binary_cmd} run normal-impact {args}")
    return "\n".join(lines) + "\n"
