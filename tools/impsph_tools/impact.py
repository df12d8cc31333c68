"""The paper's figures on the normal impact (or another scene): the old and the new IMP at CFL 10, one
panel per set-up. "converged": the driver's defaults (adaptive steps, Anderson), mid-point positions,
every step converged to the tolerance. "paper": the paper's own set-up, as AQUAgpusph runs it: a fixed
step, 1600 relaxed iterations whether they converge or not, positions held at the step start; alpha
starts at 0.99 and is held (alpha ratio 1) or raised geometrically (1 - alpha shrinks by the ratio each
iteration). "preconditioned": the paper's set-up converged (fixed step, positions held, Newton-Krylov
with the acoustic Schur preconditioner, every step to the tolerance)."""
import concurrent.futures
import math
import os
import statistics

from . import figures, runs

SCHEMES = [("imp-arithmetic", "old IMP (arithmetic mid-point)", "tab:red"),
           ("imp-geometric", "new IMP (geometric mid-point)", "tab:blue")]

# The claims the converged panel must show (the main job fails loudly when it does not).
NEW_STATE_BOUND = 1e-5  # max |E - E0| / E0 of the new IMP through the run
OLD_OVER_NEW = 100.0    # the old rule's final state drift over the new rule's, at least

# --preset aquagpusph: the set-up of the paper's own runs (nx 400, h = 4 dx, Ma 0.01), with the paper's
# relaxation raised geometrically, beside the same set-up converged. The paper gives no ratio: 0.999
# takes 1 - alpha from 0.01 to 2.0e-3 over the 1600 iterations (docs/paper_preset/README.md).
PRESETS = {"aquagpusph": dict(nx=400, hdx=4.0, mach=0.01, alpha_ratio=0.999, panels=("paper", "preconditioned"))}
PANELS = ("converged", "paper", "preconditioned")


def schedule_text(alpha, alpha_ratio, iters=1600):
    """The relaxation schedule in words; alpha at the last of iters iterations when it moves."""
    if alpha_ratio == 1:
        return f"alpha {alpha:g} held"
    end = 1 - (1 - alpha) * alpha_ratio ** (iters - 1)
    return f"alpha from {alpha:g}, 1 - alpha x {alpha_ratio:g} an iteration (to {end:.4g} at {iters})"


def panel_settings(panel, cfl, tol, iters, alpha, alpha_ratio=1.0):
    """(driver arguments, caption) of a panel."""
    if panel == "converged":
        return (["--tol", tol],
                f"requested CFL {cfl:g}, adaptive steps, Anderson, mid-point positions, every step to tol {tol:g}")
    if panel == "preconditioned":
        return (["--dt-control", "fixed", "--positions", "start", "--solver", "newton", "--preconditioner", "schur",
                 "--tol", tol],
                f"the paper's set-up converged: CFL {cfl:g} fixed, positions at the step start, Newton-Krylov with "
                f"the Schur preconditioner, every step to tol {tol:g}")
    relax = ["--relax", "fixed"] if alpha_ratio == 1 else ["--relax", "geometric", "--alpha-ratio", alpha_ratio]
    return (["--dt-control", "fixed", "--solver", "relax", *relax, "--alpha", alpha, "--max-iters", iters,
             "--positions", "start", "--allow-unconverged"],
            f"paper's set-up: CFL {cfl:g} fixed, {iters} relaxed iterations ({schedule_text(alpha, alpha_ratio, iters)}), "
            "positions at the step start")


def run_impact(binary, out, nx, cfl, iters, alpha, mach, hdx, tol=1e-8, panels=("converged", "paper"), t_end=3.0,
               threads=0, scene=runs.SCENE, alpha_ratio=1.0, jobs=1, reuse=False):
    """Runs both rules for every panel into out/PANEL/SCHEME, `jobs` runs at a time (reuse: read a run
    that has its summary.json instead); {panel: (caption, {scheme: (dir, code, summary)})}. Captions
    name the resolution and Mach number."""
    where = f"nx {nx}, h = {hdx:g} dx, Ma {mach:g}"
    planned = []
    for panel in panels:
        args, caption = panel_settings(panel, cfl, tol, iters, alpha, alpha_ratio)
        for scheme, _, _ in SCHEMES:
            common = ["--scheme", scheme, "--nx", nx, "--cfl", cfl, "--mach", mach, "--hdx", hdx, "--t-end", t_end,
                      "--log-residuals"] + (["--threads", threads] if threads else [])
            planned.append((panel, f"{where}; {caption}", scheme, os.path.join(out, panel, scheme), common + args))
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        done = list(pool.map(lambda p: (reuse and _read_run(p[3])) or runs.run(binary, p[3], p[4], scene=scene),
                             planned))
    results = {}
    for (panel, caption, scheme, d, _), (code, summary) in zip(planned, done):
        results.setdefault(panel, (caption, {}))[1][scheme] = (d, code, summary)
    return results


def _read_run(d):
    """(exit code, summary) of a finished run in d, or None."""
    summary = runs.read_summary(d)
    if summary is None:
        return None
    return {"ok": 0, "suspect": 4}.get(summary.get("status"), 3), summary


def energy_table(d):
    return runs.read_csv(os.path.join(d, "energy.csv"))


# impact.csv: one row per panel and rule, what the README's "What it shows" cites.
CSV_HEADER = ["panel", "scheme", "status", "steps", "rejected_steps", "sweeps", "cfl_mean", "drift_final",
              "drift_max", "int_drift_max", "residual_worst", "wall_s"]


def summary_rows(results):
    """impact.csv's rows: drift_max is the signed state drift (E - E0) / E0 of largest size,
    int_drift_max the largest |E_int - E0| / E0."""
    rows = []
    for panel, (_, per_scheme) in results.items():
        for scheme, (d, _, s) in per_scheme.items():
            e = energy_table(d)
            e0 = e["E"][0]
            state = [(v - e0) / e0 for v in e["E"]]
            rows.append({"panel": panel, "scheme": scheme, "status": s["status"], "steps": s["steps"],
                         "rejected_steps": s["rejected_steps"], "sweeps": s["sweeps"], "cfl_mean": s["cfl_mean"],
                         "drift_final": state[-1], "drift_max": max(state, key=abs),
                         "int_drift_max": max(abs(v - e0) / e0 for v in e["E_int"]),
                         "residual_worst": s["residual_worst"], "wall_s": s["wall_s"]})
    return rows


def checks(results):
    """The claims of the converged panels: [(text, holds)]. The defaults' panel ("converged", mid-point
    positions, Ma 0.1) must also show the old rule drifting; the preconditioned one only that every
    step converged and the new rule held its state energy."""
    out = []
    for panel in ("converged", "preconditioned"):
        if panel not in results:
            continue
        runs_ = results[panel][1]
        new_d = runs_["imp-geometric"][0]
        new_max = runs.max_state_drift(new_d)
        unconverged = sum(s["unconverged_steps"] for _, _, s in runs_.values())
        out.append((f"{panel}: new IMP: max |E - E0| / E0 = {new_max:.2e} <= {NEW_STATE_BOUND:g}",
                    new_max <= NEW_STATE_BOUND))
        if panel == "converged":
            new_end = abs(runs_["imp-geometric"][2]["drift_state"])
            old_end = abs(runs_["imp-arithmetic"][2]["drift_state"])
            ratio = old_end / new_end if new_end > 0 else math.inf
            out.append((f"old / new final state drift = {ratio:.3g} >= {OLD_OVER_NEW:g}", ratio >= OLD_OVER_NEW))
        out.append((f"{panel}: unconverged steps: {unconverged}", unconverged == 0))
    return out


def step_histories(d):
    """{step: [attempt, ...]} of a run's residuals.csv, an attempt a list of (iteration, residual); the
    last attempt of a step is the accepted one."""
    res = runs.read_csv(os.path.join(d, "residuals.csv"))
    by_step = {}
    for i, v, step in zip(res["iter"], res["residual"], res["step"]):
        by_step.setdefault(int(step), []).append((int(i), v))
    return {step: _attempts(points) for step, points in sorted(by_step.items())}


def _median_history(histories):
    """(iterations, median over the histories that reach each iteration) of [(m, residual), ...] lists."""
    at = {}
    for h in histories:
        for m, v in h:
            at.setdefault(m, []).append(v)
    ms = sorted(at)
    return ms, [statistics.median(at[m]) for m in ms]


# fig1_lag.csv: the new rule's residual against the old one's at the same step and iteration, for the
# panels with fixed steps (the steps of both rules then cover the same times).
LAG_HEADER = ["panel", "iteration", "steps", "old_median", "new_median", "new_over_old_median", "steps_new_above"]


def lag_rows(results, iterations=(0, 10, 50, 100, 200, 400, 800, 1200, 1599)):
    rows = []
    for panel, (_, per_scheme) in results.items():
        if panel == "converged":
            continue
        old = {k: dict(a[-1]) for k, a in step_histories(per_scheme["imp-arithmetic"][0]).items()}
        new = {k: dict(a[-1]) for k, a in step_histories(per_scheme["imp-geometric"][0]).items()}
        for m in iterations:
            pairs = [(old[k][m], new[k][m]) for k in old if k in new and m in old[k] and m in new[k]]
            if not pairs:
                continue
            ratios = [n / o for o, n in pairs if o > 0] or [math.nan]
            medians = [statistics.median(o for o, _ in pairs), statistics.median(n for _, n in pairs),
                       statistics.median(ratios)]
            rows.append([panel, m, len(pairs), *(f"{v:.4g}" for v in medians), sum(n > o for o, n in pairs)])
    return rows


def _attempts(points):
    """A step's (iteration, residual) rows split into its attempts (the iteration count restarts at 0)."""
    out = []
    for i, v in points:
        if i == 0 or not out:
            out.append([])
        out[-1].append((i, v))
    return out


def _wall(summary):
    """The run's wall time and thread count, for a legend."""
    return f"{summary['wall_s']:.0f} s on {summary.get('threads', '?')} thread(s)"


def _axes(plt, results):
    panels = list(results)
    fig, axes = plt.subplots(1, len(panels), figsize=(6.4 * len(panels), 4.6), squeeze=False)
    return fig, zip(panels, axes[0])


def _caption(ax, text, xlabel, ylabel):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title("\n".join(_wrap(text, 70)), fontsize=8.5)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def _wrap(text, width):
    lines, line = [], ""
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}".strip()
    return lines + [line]


def plot_impact(results, out, plt):
    """Fig. 1 (residual against iteration), Fig. 2 (integrated and state energy), one panel per set-up;
    and Ek, Ec, E of the first panel."""
    files = []
    fig, pairs = _axes(plt, results)
    for panel, ax in pairs:
        caption, per_scheme = results[panel]
        for scheme, label, colour in SCHEMES:
            histories = step_histories(per_scheme[scheme][0])
            rejected = 0
            for attempts in histories.values():
                for points in attempts[:-1]:
                    ax.semilogy(*zip(*points), color=colour, alpha=0.25, lw=0.4, ls=":")
                    rejected += 1
                ax.semilogy(*zip(*attempts[-1]), color=colour, alpha=0.3, lw=0.5)
            m, med = _median_history([a[-1] for a in histories.values()])
            extra = f", {rejected} rejected dotted" if rejected else ""
            ax.semilogy(m, med, color=colour, lw=2.0,
                        label=f"{label.split(' (')[0]}, {_wall(per_scheme[scheme][2])}: {len(histories)} steps{extra}")
        _caption(ax, f"Fig. 1 ({panel}): {caption}. Thin: every step; bold: the median over the steps still "
                 "iterating", "inner iteration m", "95th percentile of the residual")
    files.append(figures.save(plt, fig, out, "fig1_residual.png"))

    fig, pairs = _axes(plt, results)
    for panel, ax in pairs:
        caption, per_scheme = results[panel]
        for scheme, label, colour in SCHEMES:
            e = energy_table(per_scheme[scheme][0])
            e0 = e["E"][0]
            ax.plot(e["t_c0"], [v / e0 - 1 for v in e["E_int"]], color=colour, lw=1.6,
                    label=f"{label}, {_wall(per_scheme[scheme][2])}: integrated")
            ax.plot(e["t_c0"], [v / e0 - 1 for v in e["E"]], color=colour, lw=1.6, ls="--", label=f"{label}: state")
        ax.set_yscale("symlog", linthresh=1e-9)
        _caption(ax, f"Fig. 2 ({panel}): {caption}", "t c0", "E / E0 - 1")
    files.append(figures.save(plt, fig, out, "fig2_energy.png"))

    first = next(iter(results))
    caption, per_scheme = results[first]
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for scheme, label, colour in SCHEMES:
        e = energy_table(per_scheme[scheme][0])
        e0 = e["E"][0]
        for key, ls in (("Ek", "-"), ("Ec", ":"), ("E", "--")):
            ax.plot(e["t_c0"], [v / e0 for v in e[key]], color=colour, ls=ls, lw=1.3, label=f"{label}: {key}")
    _caption(ax, f"Kinetic, compression and total state energy ({first}): {caption}", "t c0", "energy / E0")
    files.append(figures.save(plt, fig, out, "energies.png"))
    return files
