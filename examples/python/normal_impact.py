"""The normal impact stepped from Python, with its energies plotted (Matplotlib, Agg: a PNG).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/normal_impact.py [--nx 40] [--png energy.png]

Two blocks of fluid meet head on. The IMP keeps the state energy E = Ek + Ec equal to the
integrated energy E0 + int (Pk + Pc) dt to the fixed point's tolerance; the plot shows the
exchange of kinetic and compression energy and the drift of E.
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import impsph  # noqa: E402

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--nx", type=int, default=40, help="particles across the box")
ap.add_argument("--cfl", type=float, default=2.0)
ap.add_argument("--t-end", type=float, default=1.0, help="in t c0")
ap.add_argument("--png", default="normal_impact_energy.png")
args = ap.parse_args()

with impsph.Simulation("normal-impact", nx=args.nx, cfl=args.cfl, t_end=args.t_end, quiet=True) as sim:
    while not sim.finished:
        sim.step()
        rho = sim.fields["rho"]  # a view onto the particles' densities
        if sim.steps % 5 == 0:
            print(f"step {sim.steps:4d}  t c0 {sim.time:.3f}  rho in [{rho.min():.6f}, {rho.max():.6f}]")
    e = sim.energy
summary = sim.summary  # after the run was closed: its final status

E0 = e["E"][0]
fig, ax = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
ax[0].plot(e["t_c0"], e["Ek"] / E0, label="kinetic")
ax[0].plot(e["t_c0"], e["Ec"] / E0, label="compression")
ax[0].plot(e["t_c0"], e["E"] / E0, label="E")
ax[0].set_ylabel("energy / E0")
ax[0].legend()
ax[1].plot(e["t_c0"], (e["E"] - E0) / E0, label="state E")
ax[1].plot(e["t_c0"], (e["E_int"] - E0) / E0, "--", label="integrated E_int")
ax[1].set_xlabel("t c0")
ax[1].set_ylabel("(E - E0) / E0")
ax[1].legend()
fig.tight_layout()
fig.savefig(args.png, dpi=100)
print(f"{summary['scheme']}: {summary['particles']} particles, {summary['steps']} steps, "
      f"state drift {summary['drift_state']:+.3e}, status {summary['status']}; wrote {args.png}")
