"""The paper's figures: old and new IMP at CFL 10, 1600 relaxed iterations (on the normal impact unless
another scene is given)."""
import os

from . import runs

SCHEMES = [("imp-arithmetic", "old IMP (arithmetic mid-point)", "tab:red"),
           ("imp-geometric", "new IMP (geometric mid-point)", "tab:blue")]


def run_impact(binary, out, nx, cfl, iters, alpha, mach, hdx, extra=(), scene=runs.SCENE):
    results = {}
    for scheme, _, _ in SCHEMES:
        d = os.path.join(out, scheme)
        code, summary = runs.run(binary, d, ["--scheme", scheme, "--nx", nx, "--cfl", cfl, "--mach", mach,
                                             "--hdx", hdx, "--max-iters", iters, "--solver", "relax", "--relax", "fixed",
                                             "--alpha", alpha, "--log-residuals", *extra], scene=scene)
        results[scheme] = (d, code, summary)
    return results


def _finish(fig, ax, path, xlabel, ylabel, title, **legend):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, **legend)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    return path


def plot_impact(results, out, plt):
    """Fig. 1 (residual against iteration), Fig. 2 (integrated and state energy) and Ek, Ec, E."""
    files = []
    data = {s: (runs.read_csv(os.path.join(d, "energy.csv")), runs.read_csv(os.path.join(d, "residuals.csv")))
            for s, (d, _, _) in results.items()}

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for scheme, label, colour in SCHEMES:
        _, res = data[scheme]
        steps = sorted(set(int(s) for s in res["step"]))
        shown = [steps[0], steps[len(steps) // 2], steps[-1]] if len(steps) > 2 else steps
        for k, step in enumerate(shown):
            it = [i for i, s in zip(res["iter"], res["step"]) if int(s) == step]
            r = [v for v, s in zip(res["residual"], res["step"]) if int(s) == step]
            ax.semilogy(it, r, color=colour, alpha=1.0 - 0.3 * k, lw=1.2, label=f"{label}, step {step}")
    files.append(_finish(fig, ax, os.path.join(out, "fig1_residual.png"), "inner iteration m",
                         "95th percentile of the residual", "Fig. 1: fixed-point convergence"))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for scheme, label, colour in SCHEMES:
        e, _ = data[scheme]
        e0 = e["E"][0]
        ax.plot(e["t_c0"], [v / e0 for v in e["E_int"]], color=colour, lw=1.6, label=f"{label}: integrated")
        ax.plot(e["t_c0"], [v / e0 for v in e["E"]], color=colour, lw=1.6, ls="--", label=f"{label}: state")
    files.append(_finish(fig, ax, os.path.join(out, "fig2_energy.png"), "t c0", "E / E0",
                         "Fig. 2: total energy, integrated (solid) and state (dashed)"))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for scheme, label, colour in SCHEMES:
        e, _ = data[scheme]
        e0 = e["E"][0]
        for key, ls in (("Ek", "-"), ("Ec", ":"), ("E", "--")):
            ax.plot(e["t_c0"], [v / e0 for v in e[key]], color=colour, ls=ls, lw=1.3, label=f"{label}: {key}")
    files.append(_finish(fig, ax, os.path.join(out, "energies.png"), "t c0", "energy / E0",
                         "Kinetic, compression and total state energy", ncol=2))
    plt.close(fig)
    return files
