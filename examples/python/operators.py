"""The skew-adjoint operators on your own fields, and their skew-adjointness in a few lines of NumPy.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/operators.py [--nx 64]

A lattice in the periodic unit square, p = sin(2 pi x) cos(2 pi y) and a velocity u;
impsph computes <grad p> and <div u> on these arrays in place (no copies), the example compares
<grad p> with the exact gradient and checks sum_i V_i u_i . <grad p>_i = -sum_i V_i p_i <div u>_i.
"""
import argparse
import sys

import numpy as np

import impsph

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--nx", type=int, default=64, help="particles per side")
nx = ap.parse_args().nx

# Your arrays: (N, 2) fields in Fortran order (one contiguous column per axis), (N,) scalars.
dx = 1.0 / nx
g = (np.arange(nx) + 0.5) * dx
X, Y = np.meshgrid(g, g, indexing="ij")
x = np.asfortranarray(np.column_stack([X.ravel(), Y.ravel()]))
c, s = np.cos(2 * np.pi * x), np.sin(2 * np.pi * x)
u = np.asfortranarray(np.column_stack([c[:, 0] * c[:, 1] + s[:, 1] ** 2, -s[:, 0] * s[:, 1]]))
p = np.sin(2 * np.pi * x[:, 0]) * np.cos(2 * np.pi * x[:, 1])
vol = np.full(len(p), dx * dx)
h = 2 * dx

cells = impsph.CellList(2 * h, boundary="periodic", lo=[0, 0], hi=[1, 1])
cells.sort(x, u=u, vol=vol, p=p)  # reorders the arrays in place into cell order
grad, div = impsph.grad_div(cells, x, u, vol, p, h=h)

exact = 2 * np.pi * np.column_stack([np.cos(2 * np.pi * x[:, 0]) * np.cos(2 * np.pi * x[:, 1]),
                                     -np.sin(2 * np.pi * x[:, 0]) * np.sin(2 * np.pi * x[:, 1])])
err = np.abs(grad - exact).max() / np.abs(exact).max()

# Skew-adjointness: the two sums cancel to rounding.
lhs = np.sum(vol * np.einsum("ij,ij->i", u, grad))
rhs = -np.sum(vol * p * div)
scale = np.sum(vol * np.abs(np.einsum("ij,ij->i", u, grad))) + np.sum(vol * np.abs(p * div))
imbalance = abs(lhs - rhs) / scale

print(f"impsph {impsph.__version__} ({impsph.simd_arch()}), N = {len(p)}, h = {h:g}")
print(f"max |<grad p> - grad p| / max |grad p| = {err:.3e}")
print(f"sum V u.<grad p> = {lhs:.17g}")
print(f"-sum V p <div u> = {rhs:.17g}")
print(f"relative imbalance = {imbalance:.3e}")
sys.exit(0 if imbalance < 1e-12 and err < 0.05 else 1)
