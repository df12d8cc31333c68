#!/usr/bin/python3
"""Solvers for the acoustic Schur complement of the implicit mid-point step: iterations against CFL.

The Newton system of the IMP step is preconditioned by the acoustic Schur complement

    K = diag(V / (rho c^2)) + theta^2 G^T diag(V / rho) G,

which is symmetric positive definite. This study takes it on a uniform periodic nx x nx lattice of
the unit square with rho = c = 1 and divides it by V:

    K = I + s^2 A,   A = Gx^T Gx + Gy^T Gy,   s = theta c = CFL h / 2,

where G is the SPH gradient of the skew-adjoint pair, (G p)_i = sum_j V_j (p_i + p_j) grad_i W_ij
(Wendland C2, 2D, support 2h, h = 2 dx). It asks which solver for K costs a bounded amount per
application as the CFL grows. Every row is a conjugate-gradient solve of K x = b from x = 0 to
||r|| <= 1e-8 ||b|| (the unpreconditioned residual, also for PETSc), b standard normal (seed 1).

Studies (the `study` column of the CSV; `variant` names the configuration):
  plain_cg        CG without a preconditioner.
  gamg            PETSc CG + GAMG (smoothed aggregation): the defaults, square_graph 0, a drop
                  threshold of 0.1, 4 smoother steps, each with and without the near-null space of
                  the four lattice parity vectors 1, (-1)^i, (-1)^j, (-1)^(i+j). coarse_size is the
                  first coarse level. Needs petsc4py (python3-petsc4py); without it these rows are skipped
                  and the skip is printed and written to the CSV as a comment line.
  equivalent      PCG with the exact inverse (splu) of I + s^2 A' where A' is A of a "spectrally
                  equivalent" gradient: `parity` keeps only the pairs whose offset is odd along the
                  derivative and even across it; `narrow` is the kernel with h = dx.
  twolevel_cheb   two-level smoothed aggregation, Chebyshev smoother (degree 3 on D^-1 K over
                  [lmax/30, lmax], 2 pre and 2 post), exact coarse solve; coarse spaces of parity
                  families on aggregates: s = smooth, x = (-1)^i, y = (-1)^j, xy = (-1)^(i+j), each
                  with its aggregate shape (4x1 = 4 along i, 1 along j).
  twolevel_line   the same cycle with an alternating x-line / y-line damped block-Jacobi smoother
                  (one x then one y step before the coarse correction, y then x after).
  twolevel_patch  the same cycle with damped block Jacobi on 8x8 patches, then on patches shifted by
                  (4, 4).
setup_s is the preconditioner's construction (splu, ARPACK's lmax, prolongator, coarse LU, block
factorizations, or KSPSetUp), solve_s the iterations; both from time.perf_counter on one thread.
K itself is built once per (nx, CFL) and not timed.

The twolevel_cheb coarse spaces with 1-wide or 2-wide parity aggregates hold more than a quarter of
the unknowns, and their coarse LU dominates the run time: they run at nx <= 64 only.

A second CSV (--symbol, default schur_symbol.csv beside --out) holds the lattice symbol of A on the
nx = 64 lattice (the Fourier transform of one column) for the three gradients, along kx (ky = 0),
the diagonal kx = ky, and the edge kx = pi, k = 0..32 in units of 2 pi / 64.

Run (about 10 minutes on one core for the default set):
  tools/schur_study.py                               # docs/schur_study.csv and docs/schur_symbol.csv
  tools/schur_study.py --nx 64 --cfl 10,100
  tools/schur_study.py --quick --out /tmp/s/schur_study.csv   # nx 32, CFL 10 and 50: for a test
"""
import os

# One thread: the times compare algorithms, not BLAS threading.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HEADER = ["study", "nx", "cfl", "variant", "iterations", "coarse_size", "setup_s", "solve_s"]
HDX = 2.0            # h / dx of the operator
TOL = 1e-8           # relative residual of every solve
MAXIT = 20000        # far above any row's count; a solve that reaches it stops the study
SYMBOL_NX = 64
MAX_NX_LARGE_COARSE = 64


# ---------------------------------------------------------------------------------------------
# The operator

def lattice(nx):
    """Lattice indices (i, j) of the nx x nx particles, particle number i nx + j."""
    i, j = np.meshgrid(np.arange(nx), np.arange(nx), indexing="ij")
    return i.ravel(), j.ravel()


def gradient(nx, hdx=HDX, parity=False):
    """Gx, Gy of the skew-adjoint pair on the periodic unit square, kernel h = hdx dx.

    parity=True keeps only the pairs whose lattice offset is odd along the derivative and even
    across it: that gradient does not annihilate (-1)^i f(j), so its A has no near-null edge.
    """
    dx = 1.0 / nx
    h = hdx * dx
    li, lj = lattice(nx)
    pos = np.c_[(li + 0.5) * dx, (lj + 0.5) * dx]
    pairs = cKDTree(pos, boxsize=1.0).query_pairs(2 * h, output_type="ndarray")
    a, b = np.r_[pairs[:, 0], pairs[:, 1]], np.r_[pairs[:, 1], pairs[:, 0]]
    r = pos[a] - pos[b]
    r -= np.round(r)                                   # nearest periodic image
    q = np.hypot(r[:, 0], r[:, 1]) / h
    alpha = 7.0 / (4.0 * np.pi * h * h)                # W = alpha (1 - q/2)^4 (2q + 1)
    f = -(5.0 * alpha / h**2) * (1.0 - q / 2.0) ** 3   # grad_a W_ab = f (r_a - r_b)
    n = nx * nx
    off = np.round(r / dx).astype(int)
    out = []
    for d in range(2):
        keep = np.ones(len(f), bool)
        if parity:
            keep = (off[:, d] % 2 == 1) & (off[:, 1 - d] % 2 == 0)
        g = sp.csr_matrix(((dx * dx * f * r[:, d])[keep], (a[keep], b[keep])), shape=(n, n))
        # p_i sum_j V_j grad_i W_ij: the diagonal is the row sum.
        out.append((g + sp.diags(np.asarray(g.sum(axis=1)).ravel())).tocsr())
    return out


def laplacian(nx, **kw):
    """A = Gx^T Gx + Gy^T Gy (K = I + s^2 A)."""
    gx, gy = gradient(nx, **kw)
    return (gx.T @ gx + gy.T @ gy).tocsr()


def schur(a, nx, cfl):
    """K = I + s^2 A at the given CFL, and s."""
    s = cfl * (HDX / nx) / 2.0                         # theta c = dt c / 2, dt = CFL h / c
    return (sp.identity(a.shape[0], format="csr") + s * s * a).tocsr(), s


def symbol(a, nx):
    """The lattice symbol of a translation-invariant A: the FFT of the column of particle 0."""
    col = a[:, 0].toarray().reshape(nx, nx)
    return np.real(np.fft.fft2(col))


# ---------------------------------------------------------------------------------------------
# Conjugate gradients

def pcg(k, b, precond=None):
    """Iterations of (preconditioned) CG to ||r|| <= TOL ||b|| from x = 0."""
    x = np.zeros_like(b)
    r = b.copy()
    z = precond(r) if precond else r
    p = z.copy()
    rz = r @ z
    stop = TOL * np.linalg.norm(b)
    for it in range(1, MAXIT + 1):
        kp = k @ p
        step = rz / (p @ kp)
        x += step * p
        r -= step * kp
        if np.linalg.norm(r) <= stop:
            return it
        z = precond(r) if precond else r
        rz, rz_old = r @ z, rz
        p = z + (rz / rz_old) * p
    raise RuntimeError(f"CG did not reach {TOL} in {MAXIT} iterations")


def timed_pcg(k, b, build=None):
    """Row of a PCG solve: build() -> (preconditioner, coarse size) is the timed setup."""
    t0 = time.perf_counter()
    precond, coarse = build() if build else (None, None)
    t1 = time.perf_counter()
    its = pcg(k, b, precond)
    return its, coarse, t1 - t0, time.perf_counter() - t1


# ---------------------------------------------------------------------------------------------
# Two-level smoothed aggregation

SIGNS = {"s": lambda i, j: np.ones(i.size), "x": lambda i, j: (-1.0) ** i,
         "y": lambda i, j: (-1.0) ** j, "xy": lambda i, j: (-1.0) ** (i + j)}


def tentative(nx, families):
    """One column per (family, aggregate): the family's parity sign on an ax x ay aggregate."""
    li, lj = lattice(nx)
    cols = []
    for fam, ax, ay in families:
        agg = (li // ax) * (nx // ay) + lj // ay
        cols.append(sp.csr_matrix((SIGNS[fam](li, lj), (np.arange(li.size), agg)),
                                  shape=(li.size, (nx // ax) * (nx // ay))))
    return sp.hstack(cols).tocsr()


def lambda_max(k, dinv):
    """1.05 x the largest eigenvalue of D^-1 K (ARPACK from a fixed start: deterministic)."""
    half = sp.diags(np.sqrt(dinv))
    v0 = np.random.default_rng(0).standard_normal(k.shape[0])
    return 1.05 * spla.eigsh(half @ k @ half, k=1, which="LA", v0=v0, return_eigenvectors=False)[0]


def chebyshev(k, dinv, lmax, degree=3):
    """Chebyshev smoothing step on D^-1 K over [lmax/30, lmax] (the usual SA smoother)."""
    lo, hi = lmax / 30.0, lmax
    theta, delta = (hi + lo) / 2.0, (hi - lo) / 2.0
    sigma = theta / delta

    def step(r, x):
        rho = 1.0 / sigma
        d = dinv * (r - k @ x) / theta
        for n in range(degree):
            x = x + d
            if n == degree - 1:
                return x
            rho_new = 1.0 / (2.0 * sigma - rho)
            d = rho_new * rho * d + (2.0 * rho_new / delta) * dinv * (r - k @ x)
            rho = rho_new
    return step


def block_jacobi(k, blocks, damp):
    """Damped block-Jacobi step x += damp B^-1 (r - K x), B = K restricted to equal block keys.

    B is factored in the original numbering: its graph has one component per block, so neither
    fill nor pivoting crosses blocks.
    """
    c = k.tocoo()
    same = blocks[c.row] == blocks[c.col]
    lu = spla.splu(sp.csc_matrix((c.data[same], (c.row[same], c.col[same])), shape=k.shape))
    return lambda r, x: x + damp * lu.solve(r - k @ x)


def lines(damp):
    """Smoothers (k, nx) -> steps: x-lines (fixed j, all i), then y-lines (fixed i)."""
    def steps(k, nx):
        li, lj = lattice(nx)
        return [block_jacobi(k, lj, damp), block_jacobi(k, li, damp)]
    return steps


def patches(size, damp):
    """Smoothers (k, nx) -> steps: size x size patches, then the same shifted by half a patch."""
    def steps(k, nx):
        li, lj = lattice(nx)

        def key(shift):
            return ((li + shift) % nx // size) * (nx // size) + (lj + shift) % nx // size
        return [block_jacobi(k, key(0), damp), block_jacobi(k, key(size // 2), damp)]
    return steps


def two_level(k, nx, families, smoothers=None):
    """Symmetric two-level cycle: smoothers in order, exact coarse correction, smoothers reversed.

    The prolongator is the tentative one smoothed by one damped Jacobi step, omega = 4 / (3 lmax).
    smoothers(k, nx) -> list of steps; None means two Chebyshev steps.
    """
    dinv = 1.0 / k.diagonal()
    lmax = lambda_max(k, dinv)
    p0 = tentative(nx, families)
    ps = (p0 - (4.0 / (3.0 * lmax)) * sp.diags(dinv) @ (k @ p0)).tocsr()
    coarse = spla.splu((ps.T @ k @ ps).tocsc())
    steps = smoothers(k, nx) if smoothers else [chebyshev(k, dinv, lmax)] * 2

    def apply(r):
        x = np.zeros_like(r)
        for step in steps:
            x = step(r, x)
        x = x + ps @ coarse.solve(ps.T @ (r - k @ x))
        for step in reversed(steps):
            x = step(r, x)
        return x
    return apply, ps.shape[1]


# ---------------------------------------------------------------------------------------------
# PETSc GAMG

def load_petsc():
    try:
        import petsc4py
        petsc4py.init([sys.argv[0]])
        from petsc4py import PETSc
        return PETSc
    except ImportError:
        return None


def gamg(petsc, k, b, nx, options, nearnull):
    """Row of PETSc CG + GAMG with the given options (dict), optionally the parity near-null space."""
    k = k.tocsr()
    k.sort_indices()
    it_type = petsc.IntType
    mat = petsc.Mat().createAIJ(size=k.shape, csr=(k.indptr.astype(it_type), k.indices.astype(it_type),
                                                   k.data))
    mat.assemble()
    if nearnull:
        li, lj = lattice(nx)
        vecs = []
        for fam in SIGNS.values():                     # mutually orthogonal on an even lattice
            v = mat.createVecRight()
            u = fam(li, lj)
            v.setArray(u / np.linalg.norm(u))
            vecs.append(v)
        mat.setNearNullSpace(petsc.NullSpace().create(vectors=vecs))
    prefix = "schur_"
    opts = petsc.Options()
    for key, value in options.items():
        opts[prefix + key] = value
    ksp = petsc.KSP().create()
    ksp.setOptionsPrefix(prefix)
    ksp.setOperators(mat)
    ksp.setType("cg")
    ksp.getPC().setType("gamg")
    ksp.setNormType(petsc.KSP.NormType.UNPRECONDITIONED)   # the same criterion as pcg()
    ksp.setTolerances(rtol=TOL, atol=0.0, max_it=MAXIT)
    ksp.setFromOptions()
    rhs, x = mat.createVecLeft(), mat.createVecRight()
    rhs.setArray(b)
    x.set(0.0)
    t0 = time.perf_counter()
    ksp.setUp()
    t1 = time.perf_counter()
    ksp.solve(rhs, x)
    t2 = time.perf_counter()
    for key in options:
        del opts[prefix + key]
    its, reason = ksp.getIterationNumber(), ksp.getConvergedReason()
    pc = ksp.getPC()
    levels = pc.getMGLevels()
    # The interpolation into the finest level has the first coarse level's size as its columns.
    coarse = pc.getMGInterpolation(levels - 1).getSize()[1] if levels > 1 else None
    ksp.destroy()
    mat.destroy()
    if reason <= 0:
        raise RuntimeError(f"GAMG {options} did not converge: reason {reason}")
    return its, coarse, t1 - t0, t2 - t1


# ---------------------------------------------------------------------------------------------
# The studies

SMOOTH = [("s", 4, 4)]
FOUR = [("s", 4, 4), ("x", 4, 4), ("y", 4, 4), ("xy", 4, 4)]
CHEB_COARSE = {                                        # variant -> (families, largest nx)
    "smooth4x4": (SMOOTH, None),
    "smooth4x4+x4x1+y1x4": (SMOOTH + [("x", 4, 1), ("y", 1, 4)], MAX_NX_LARGE_COARSE),
    "smooth4x4+x4x2+y2x4": (SMOOTH + [("x", 4, 2), ("y", 2, 4)], MAX_NX_LARGE_COARSE),
    "four4x4": (FOUR, None),
}
GAMG = {                                               # variant -> (options, near-null space)
    "default": ({}, False),
    "default+nullspace": ({}, True),
    "square_graph0": ({"pc_gamg_square_graph": "0"}, False),
    "square_graph0+nullspace": ({"pc_gamg_square_graph": "0"}, True),
    "square_graph0+threshold0.1": ({"pc_gamg_square_graph": "0", "pc_gamg_threshold": "0.1"}, False),
    "square_graph0+threshold0.1+nullspace": ({"pc_gamg_square_graph": "0", "pc_gamg_threshold": "0.1"}, True),
    "square_graph0+threshold0.1+smooth4+nullspace": ({"pc_gamg_square_graph": "0", "pc_gamg_threshold": "0.1",
                                                      "mg_levels_ksp_max_it": "4"}, True),
}


class Case:
    """The operators of one lattice, built once and shared by every row of that nx."""

    def __init__(self, nx):
        self.nx = nx
        self.a = laplacian(nx)
        self._other = {}
        self.b = np.random.default_rng(1).standard_normal(nx * nx)

    def other(self, name):
        """A of the equivalent gradients (parity-restricted, narrow kernel h = dx)."""
        if name not in self._other:
            kw = {"parity": {"parity": True}, "narrow": {"hdx": HDX / 2}}[name]
            self._other[name] = laplacian(self.nx, **kw)
        return self._other[name]


def equivalent_row(name):
    """Row function: PCG with the exact inverse of I + s^2 A' (the same s, c = 1)."""
    def row(case, k, s):
        def build():
            lu = spla.splu((sp.identity(k.shape[0]) + s * s * case.other(name)).tocsc())
            return lu.solve, None
        return timed_pcg(k, case.b, build)
    return row


def two_level_row(families, smoothers=None):
    """Row function: PCG with one two-level cycle as the preconditioner."""
    return lambda case, k, s: timed_pcg(k, case.b, lambda: two_level(k, case.nx, families, smoothers))


def gamg_row(petsc, options, nearnull):
    return lambda case, k, s: gamg(petsc, k, case.b, case.nx, options, nearnull)


def variants(petsc):
    """(study, variant, largest nx or None, row(case, K, s) -> (its, coarse, setup, solve))."""
    out = [("plain_cg", "none", None, lambda c, k, s: timed_pcg(k, c.b))]
    if petsc:
        out += [("gamg", name, None, gamg_row(petsc, *cfg)) for name, cfg in GAMG.items()]
    out += [("equivalent", name, None, equivalent_row(name)) for name in ("parity", "narrow")]
    out += [("twolevel_cheb", name, max_nx, two_level_row(fams)) for name, (fams, max_nx) in CHEB_COARSE.items()]
    out += [("twolevel_line", f"{cname}+lines{damp}", None, two_level_row(fams, lines(damp)))
            for cname, fams in (("smooth4x4", SMOOTH), ("four4x4", FOUR)) for damp in (0.5, 0.4)]
    out.append(("twolevel_patch", "smooth4x4+patches8x8_0.5", None, two_level_row(SMOOTH, patches(8, 0.5))))
    return out


def write_symbol(path):
    nx = SYMBOL_NX
    sym = {name: symbol(a, nx) for name, a in (("wide", laplacian(nx)), ("narrow", laplacian(nx, hdx=HDX / 2)),
                                               ("parity", laplacian(nx, parity=True)))}
    peak = max(np.abs(v).max() for v in sym.values())
    half = nx // 2
    paths = {"kx": lambda k: (k, 0), "diagonal": lambda k: (k, k), "edge": lambda k: (half, k)}
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["path", "k", "wide", "narrow", "parity"])
        for pname, at in paths.items():
            for k in range(half + 1):
                # A is positive semi-definite: values at round-off level are its exact zeros.
                vals = [sym[n][at(k)] for n in ("wide", "narrow", "parity")]
                w.writerow([pname, k] + [f"{0.0 if abs(v) < 1e-12 * peak else v:.6g}" for v in vals])


def int_list(text):
    return [int(v) for v in text.split(",")]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "schur_study.csv"))
    ap.add_argument("--symbol", help="the symbol CSV (default schur_symbol.csv beside --out)")
    ap.add_argument("--nx", type=int_list, default=[64, 128])
    ap.add_argument("--cfl", type=int_list, default=[10, 50, 100, 400])
    ap.add_argument("--quick", action="store_true", help="nx 32, CFL 10 and 50 (for a test)")
    a = ap.parse_args(argv)
    if a.quick:
        a.nx, a.cfl = [32], [10, 50]
    symbol_path = a.symbol or os.path.join(os.path.dirname(os.path.abspath(a.out)), "schur_symbol.csv")
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    t_start = time.perf_counter()

    write_symbol(symbol_path)
    print("wrote", symbol_path, flush=True)

    petsc = load_petsc()
    cases = {nx: Case(nx) for nx in a.nx}
    with open(a.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(HEADER)
        if petsc is None:
            note = "# gamg rows skipped: petsc4py is missing (install python3-petsc4py)"
            print(note.lstrip("# "), flush=True)
            f.write(note + "\n")
        for study, variant, max_nx, row in variants(petsc):
            for nx in a.nx:
                if max_nx and nx > max_nx:
                    continue
                for cfl in a.cfl:
                    k, s = schur(cases[nx].a, nx, cfl)
                    its, coarse, setup, solve = row(cases[nx], k, s)
                    w.writerow([study, nx, cfl, variant, its, "" if coarse is None else coarse,
                                f"{setup:.4f}", f"{solve:.4f}"])
                    f.flush()
                    print(f"{study:15s} {variant:45s} nx {nx:4d} cfl {cfl:4d}: {its:5d} its"
                          f" (coarse {coarse}) setup {setup:.3f} s solve {solve:.3f} s", flush=True)
    print("wrote", a.out)
    print(f"run time {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
