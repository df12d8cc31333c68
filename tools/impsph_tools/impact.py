"""The paper's figures on the normal impact (or another scene): the old and the new IMP at CFL 10, in two
panels. "converged": the driver's defaults (adaptive steps, Anderson), mid-point positions, every step
converged to the tolerance. "paper": the paper's own set-up, as AQUAgpusph runs it: a fixed step,
1600 relaxed iterations (alpha 0.99) whether they converge or not, positions held at the step start."""
import math
import os

from . import figures, runs

SCHEMES = [("imp-arithmetic", "old IMP (arithmetic mid-point)", "tab:red"),
           ("imp-geometric", "new IMP (geometric mid-point)", "tab:blue")]

# The claims the converged panel must show (the main job fails loudly when it does not).
NEW_STATE_BOUND = 1e-5  # max |E - E0| / E0 of the new IMP through the run
OLD_OVER_NEW = 100.0    # the old rule's final state drift over the new rule's, at least

# --preset aquagpusph: the set-up of the paper's own runs (nx 400, h = 4 dx, Ma 0.01), paper panel only.
PRESETS = {"aquagpusph": dict(nx=400, hdx=4.0, mach=0.01, panels=("paper",))}


def panel_settings(panel, cfl, tol, iters, alpha):
    """(driver arguments, caption) of a panel."""
    if panel == "converged":
        return (["--tol", tol],
                f"requested CFL {cfl:g}, adaptive steps, Anderson, mid-point positions, every step to tol {tol:g}")
    return (["--dt-control", "fixed", "--solver", "relax", "--relax", "fixed", "--alpha", alpha, "--max-iters", iters,
             "--positions", "start", "--allow-unconverged"],
            f"paper's set-up: CFL {cfl:g} fixed, {iters} relaxed iterations (alpha {alpha:g}), positions at the step start")


def run_impact(binary, out, nx, cfl, iters, alpha, mach, hdx, tol=1e-8, panels=("converged", "paper"), t_end=3.0,
               threads=0, scene=runs.SCENE):
    """Runs both rules for every panel into out/PANEL/SCHEME; {panel: (caption, {scheme: (dir, code, summary)})}."""
    results = {}
    for panel in panels:
        args, caption = panel_settings(panel, cfl, tol, iters, alpha)
        per_scheme = {}
        for scheme, _, _ in SCHEMES:
            d = os.path.join(out, panel, scheme)
            common = ["--scheme", scheme, "--nx", nx, "--cfl", cfl, "--mach", mach, "--hdx", hdx, "--t-end", t_end,
                      "--log-residuals"] + (["--threads", threads] if threads else [])
            code, summary = runs.run(binary, d, common + args, scene=scene)
            per_scheme[scheme] = (d, code, summary)
        results[panel] = (caption, per_scheme)
    return results


def energy_table(d):
    return runs.read_csv(os.path.join(d, "energy.csv"))


# impact.csv: one row per panel and rule, what the README's "What it shows" cites.
CSV_HEADER = ["panel", "scheme", "status", "steps", "rejected_steps", "sweeps", "cfl_mean", "drift_final",
              "drift_max", "int_drift_max", "residual_worst"]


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
                         "residual_worst": s["residual_worst"]})
    return rows


def checks(results):
    """The converged panel's claims: [(text, holds)]."""
    if "converged" not in results:
        return []
    runs_ = results["converged"][1]
    new_d = runs_["imp-geometric"][0]
    new_max = runs.max_state_drift(new_d)
    new_end = abs(runs_["imp-geometric"][2]["drift_state"])
    old_end = abs(runs_["imp-arithmetic"][2]["drift_state"])
    unconverged = sum(s["unconverged_steps"] for _, _, s in runs_.values())
    ratio = old_end / new_end if new_end > 0 else math.inf
    return [(f"new IMP: max |E - E0| / E0 = {new_max:.2e} <= {NEW_STATE_BOUND:g}", new_max <= NEW_STATE_BOUND),
            (f"old / new final state drift = {ratio:.3g} >= {OLD_OVER_NEW:g}", ratio >= OLD_OVER_NEW),
            (f"unconverged steps: {unconverged}", unconverged == 0)]


def _attempts(points):
    """A step's (iteration, residual) rows split into its attempts (the iteration count restarts at 0)."""
    out = []
    for i, v in points:
        if i == 0 or not out:
            out.append([])
        out[-1].append((i, v))
    return out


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
            res = runs.read_csv(os.path.join(per_scheme[scheme][0], "residuals.csv"))
            steps = sorted(set(int(s) for s in res["step"]))
            shown = [steps[0], steps[len(steps) // 2], steps[-1]] if len(steps) > 2 else steps
            for k, step in enumerate(shown):
                attempts = _attempts([(i, v) for i, v, s in zip(res["iter"], res["residual"], res["step"])
                                      if int(s) == step])
                for a, points in enumerate(attempts):
                    accepted = a == len(attempts) - 1
                    extra = f" ({len(attempts) - 1} rejected, dotted)" if accepted and len(attempts) > 1 else ""
                    ax.semilogy(*zip(*points), color=colour, alpha=1.0 - 0.3 * k, lw=1.2 if accepted else 0.8,
                                ls="-" if accepted else ":", label=f"{label}, step {step}{extra}" if accepted else None)
        _caption(ax, f"Fig. 1 ({panel}): {caption}", "inner iteration m", "95th percentile of the residual")
    files.append(figures.save(plt, fig, out, "fig1_residual.png"))

    fig, pairs = _axes(plt, results)
    for panel, ax in pairs:
        caption, per_scheme = results[panel]
        for scheme, label, colour in SCHEMES:
            e = energy_table(per_scheme[scheme][0])
            e0 = e["E"][0]
            ax.plot(e["t_c0"], [v / e0 - 1 for v in e["E_int"]], color=colour, lw=1.6, label=f"{label}: integrated")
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
