"""Time to solution against particle count: the driver's defaults (the new IMP, Anderson, adaptive steps at
requested CFL 10; the cheapest run that keeps the state energy within 1e-6 in the accuracy study) on
the normal impact, to t c0 = 3, in 2D and 3D.

Every point is a run's measured wall time to the end it reached: a size given a shorter end
(--sizes DIM:NX:T_END) is plotted and tabulated at that end and labelled so, never scaled (a run's
early phase is not its average). The columns wall_to_end_s and sweeps_to_end hold the run's own
figures when it reached t c0 = 3 and are empty otherwise; scaled_to is empty. The time step is a CFL of h / c0, and h = hdx / nx, so the number of steps to a fixed
t c0 grows like nx = N^(1/dim): the time to solution grows like N^(1 + 1/dim) at a fixed sweep
rate and a fixed number of iterations per step."""
import math
import os

from . import figures, runs

CSV_HEADER = ["dim", "nx", "particles", "t_c0", "scaled_to", "steps", "cfl_mean", "sweeps", "sweeps_per_step",
              "sweeps_to_end", "wall_s", "wall_to_end_s", "max_state_drift", "unconverged_steps", "threads"]
T_END = 3.0


def run_all(binary, out, sizes, cfl, threads, log=print):
    """sizes: [(dim, nx, t_end)], one run after the other."""
    rows = []
    for dim, nx, t_end in sizes:
        d = os.path.join(out, "runs", f"d{dim}_nx{nx}")
        code, s = runs.run(binary, d, ["--dim", dim, "--nx", nx, "--cfl", cfl, "--t-end", f"{t_end:g}",
                                       "--threads", threads])
        drift = runs.max_state_drift(d)
        t = s["t_c0"]
        ended = _reached_end(t)
        rows.append({"dim": dim, "nx": nx, "particles": s["particles"], "t_c0": t, "scaled_to": None,
                     "steps": s["steps"], "cfl_mean": s["cfl_mean"], "sweeps": s["sweeps"],
                     "sweeps_per_step": s["sweeps"] / max(1, s["steps"]),
                     "sweeps_to_end": s["sweeps"] if ended else None, "wall_s": s["wall_s"],
                     "wall_to_end_s": s["wall_s"] if ended else None, "max_state_drift": drift,
                     "unconverged_steps": s["unconverged_steps"], "threads": threads})
        log(f"{dim}D nx {nx}: exit {code}, {s['particles']} particles, {s['steps']} steps to t c0 {t:g}, "
            f"{s['wall_s']:.1f} s")
    return rows


def _reached_end(t_c0):
    return t_c0 >= T_END * (1 - 1e-9)


def exponent(rows, key):
    """Least-squares slope of log(key) against log(particles)."""
    if len(rows) < 2:
        return math.nan
    rows = [r for r in rows if r[key] not in (None, "")]
    if len(rows) < 2:
        return math.nan
    xs = [math.log(r["particles"]) for r in rows]
    ys = [math.log(r[key]) for r in rows]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else math.nan


def plot(rows, out, plt, cpu=""):
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for dim, colour in ((2, "tab:blue"), (3, "tab:red")):
        mine = sorted((r for r in rows if r["dim"] == dim), key=lambda r: r["particles"])
        if not mine:
            continue
        ns = [r["particles"] for r in mine]
        ended = [r for r in mine if _reached_end(r["t_c0"])]
        ax.loglog([r["particles"] for r in ended], [r["wall_s"] for r in ended], "o-", color=colour,
                  label=f"{dim}D, to t c0 = 3 (slope {exponent(mine, 'wall_to_end_s'):.2f})")
        for r in mine:
            if not _reached_end(r["t_c0"]):  # where a shorter run ended: its own time, labelled
                ax.loglog([r["particles"]], [r["wall_s"]], "s", mfc="none", color=colour)
                ax.annotate(f"only to t c0 {r['t_c0']:g}", (r["particles"], r["wall_s"]),
                            textcoords="offset points", xytext=(4, -10), fontsize=6, color=colour)
        n0, w0 = ns[0], mine[0]["wall_s"]
        ax.loglog(ns, [w0 * (n / n0) ** (1 + 1 / dim) for n in ns], ls=":", color=colour, lw=1,
                  label=f"N^{1 + 1 / dim:.2f} (steps grow like N^(1/{dim}))")
    ax.set_xlabel("particles N")
    ax.set_ylabel("wall time to the run's end [s]")
    threads = ", ".join(sorted({str(r["threads"]) for r in rows}))
    ax.set_title(f"Time to solution: the new IMP with the driver's defaults, requested CFL 10\n{cpu}, "
                 f"{threads} thread(s)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return figures.save(plt, fig, out, "time_to_solution.png")


def report(rows, header):
    out = [header, "", __doc__.strip(), "",
           "| dim | N | simulated to t c0 | steps (mean CFL) | sweeps a step | wall s | "
           "max abs(E - E0) / E0 |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        short = "" if _reached_end(r["t_c0"]) else " (only this far)"
        out.append(f"| {r['dim']} | {r['particles']} | {r['t_c0']:g}{short} | {r['steps']} ({r['cfl_mean']:.3g}) | "
                   f"{r['sweeps_per_step']:.1f} | {r['wall_s']:.1f} | {r['max_state_drift']:.1e} |")
    for dim in (2, 3):
        mine = [r for r in rows if r["dim"] == dim]
        if len(mine) > 1:
            out.append(f"\n{dim}D, the runs to t c0 = 3: wall time grows like N^{exponent(mine, 'wall_to_end_s'):.2f}, "
                       f"sweeps like N^{exponent(mine, 'sweeps_to_end'):.2f} (the steps to a fixed time: "
                       f"N^{1 / dim:.2f} expected).")
    return "\n".join(out) + "\n"
