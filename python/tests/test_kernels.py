"""impsph.CellList and impsph.grad_div: no copies, the C++ operators' bits, skew-adjointness, bad input."""
import os
import re
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from support import REPO, impsph

REFERENCE = os.environ.get("IMPSPH_GRAD_DIV_REFERENCE")


def gamma(k, dtype):
    """Higham's gamma_k = k u / (1 - k u): the relative error bound of k rounded operations."""
    u = np.finfo(dtype).eps / 2
    return k * u / (1 - k * u)


def make(n, dim, dtype, seed=1, box=1.0, hdx=1.3):
    """Random particles in [0, box)^dim, (N, dim) arrays in Fortran order; h from the mean spacing."""
    rng = np.random.default_rng(seed)
    x = np.asfortranarray(rng.random((n, dim)) * box, dtype=dtype)
    u = np.asfortranarray(rng.standard_normal((n, dim)), dtype=dtype)
    dx = box / n ** (1 / dim)
    vol = (dx**dim * (1 + 0.1 * rng.random(n))).astype(dtype)
    p = rng.standard_normal(n).astype(dtype)
    return x, u, vol, p, hdx * dx


def cell_list(dim, dtype, h, boundary="open", box=1.0, skin=0.0):
    return impsph.CellList(2 * h, dim=dim, dtype=dtype, skin=skin, boundary=boundary, lo=[0.0] * dim, hi=[box] * dim)


def run_reference(x, u, vol, p, h, n_owned, boundary, box, path, skin=0.0):
    """The C++ library called directly (grad_div_reference): the sorted fields, grad and div, or its error."""
    n, dim = x.shape
    real = "f" if x.dtype == np.float32 else "d"
    src = np.concatenate([x.ravel(order="F"), u.ravel(order="F"), vol, p]).astype(x.dtype)
    workdir = os.environ.get("TMPDIR", "/tmp")
    fin = os.path.join(workdir, f"impsph_ref_in_{os.getpid()}.bin")
    fout = os.path.join(workdir, f"impsph_ref_out_{os.getpid()}.bin")
    src.tofile(fin)
    args = [REFERENCE, str(dim), real, str(n), str(n_owned), repr(float(h)), repr(float(skin)), boundary, "0",
            repr(float(box)), path, fin, fout]
    r = subprocess.run(args, capture_output=True, text=True)
    os.unlink(fin)
    if r.returncode != 0:
        return r.stderr.strip()
    out = np.fromfile(fout, dtype=x.dtype)
    os.unlink(fout)
    k = 0

    def take(m, cols):
        nonlocal k
        a = out[k:k + m * cols].reshape((m, cols), order="F") if cols else out[k:k + m]
        k += m * max(cols, 1)
        return a

    return dict(x=take(n, dim), u=take(n, dim), vol=take(n, 0), p=take(n, 0), grad=take(n_owned, dim),
                div=take(n_owned, 0))


def brute_force(x, u, vol, p, h, n_owned, period=None):
    """The pair sums written out in NumPy (float64), with the absolute sums that bound their rounding."""
    dim = x.shape[1]
    x, u, vol, p = (np.asarray(a, dtype=np.float64) for a in (x, u, vol, p))
    dx = x[:n_owned, None, :] - x[None, :, :]
    if period is not None:
        dx -= period * np.round(dx / period)
    r = np.sqrt((dx**2).sum(-1))
    alpha = 7 / (4 * np.pi * h * h) if dim == 2 else 21 / (16 * np.pi * h**3)
    t = 1 - r / (2 * h)
    f = np.where(r < 2 * h, -5 * alpha / h**2 * t**3, 0.0)
    vf = vol[None, :] * f
    pp = p[:n_owned, None] + p[None, :]
    du = u[None, :, :] - u[:n_owned, None, :]
    grad = ((vf * pp)[..., None] * dx).sum(1)
    div = (vf[..., None] * du * dx).sum((1, 2))
    grad_abs = ((np.abs(vf * pp))[..., None] * np.abs(dx)).sum(1)
    div_abs = (np.abs(vf)[..., None] * np.abs(du * dx)).sum((1, 2))
    neighbours = int((r < 2 * h).sum(1).max())
    return grad, div, grad_abs, div_abs, neighbours


CASES = [(dim, dtype, boundary, path) for dim in (2, 3) for dtype in (np.float32, np.float64)
         for boundary in ("open", "periodic") for path in ("simd", "scalar")]


def test_version_and_arch():
    cmake = open(os.path.join(REPO, "CMakeLists.txt")).read()
    assert impsph.__version__ == re.search(r"project\(impsph VERSION ([0-9.]+)", cmake).group(1)
    assert impsph.simd_arch() in impsph.available_simd_archs()


def test_the_library_sees_the_arrays_own_buffers():
    x, u, vol, p, h = make(500, 3, np.float64)
    cells = cell_list(3, np.float64, h)
    before = [a.ctypes.data for a in (x, u, vol, p)]
    cells.sort(x, u=u, vol=vol, p=p)
    assert [a.ctypes.data for a in (x, u, vol, p)] == before  # reordered in place
    grad = np.zeros((500, 3), order="F")
    div = np.zeros(500)
    seen = impsph._grad_div_buffers(cells, x, u, vol, p, out=(grad, div))
    col = 500 * 8
    assert seen["x"] == [x.ctypes.data + d * col for d in range(3)]
    assert seen["u"] == [u.ctypes.data + d * col for d in range(3)]
    assert seen["vol"] == vol.ctypes.data and seen["p"] == p.ctypes.data
    assert seen["grad"] == [grad.ctypes.data + d * col for d in range(3)]
    assert seen["div"] == div.ctypes.data
    g, d = impsph.grad_div(cells, x, u, vol, p, h=h, out=(grad, div))
    assert g is grad and d is div and np.any(grad != 0)


def test_sort_reorders_every_field_by_the_permutation():
    x, u, vol, p, h = make(300, 2, np.float64)
    ids = np.arange(300, dtype=np.int64)
    x0, u0, vol0, p0 = x.copy(), u.copy(), vol.copy(), p.copy()
    cells = cell_list(2, np.float64, h)
    cells.sort(x, u=u, vol=vol, p=p)
    cells.permute(ids)
    perm = cells.permutation
    assert sorted(perm) == list(range(300)) and np.any(perm != np.arange(300))
    np.testing.assert_array_equal(ids, perm)
    for a, a0 in ((x, x0), (u, u0), (vol, vol0), (p, p0)):
        np.testing.assert_array_equal(a, a0[perm])


@pytest.mark.skipif(not REFERENCE, reason="the C++ reference program is not built")
@pytest.mark.parametrize("dim,dtype,boundary,path", CASES)
def test_equals_the_cpp_operators_bit_for_bit(dim, dtype, boundary, path):
    n = 700 if dim == 2 else 900
    n_owned = n if boundary == "periodic" else n - 150  # open: the last 150 are ghosts
    x, u, vol, p, h = make(n, dim, dtype, seed=dim)
    ref = run_reference(x, u, vol, p, h, n_owned, boundary, 1.0, path)
    assert isinstance(ref, dict), ref
    cells = cell_list(dim, dtype, h, boundary)
    cells.sort(x, u=u, vol=vol, p=p, n_owned=n_owned)
    grad, div = impsph.grad_div(cells, x, u, vol, p, h=h, path=path)
    assert grad.shape == (n_owned, dim) and div.shape == (n_owned,) and grad.dtype == dtype
    for name, a in dict(x=x, u=u, vol=vol, p=p, grad=grad, div=div).items():
        assert a.tobytes(order="F") == ref[name].tobytes(order="F"), name
    assert np.any(grad != 0) and np.any(div != 0)


@pytest.mark.parametrize("dim", (2, 3))
@pytest.mark.parametrize("boundary", ("open", "periodic"))
def test_the_pair_sums_as_written(dim, boundary):
    n = 600
    n_owned = n if boundary == "periodic" else n - 100
    x, u, vol, p, h = make(n, dim, np.float64, seed=5 + dim)
    cells = cell_list(dim, np.float64, h, boundary)
    cells.sort(x, u=u, vol=vol, p=p, n_owned=n_owned)
    grad, div = impsph.grad_div(cells, x, u, vol, p, h=h)
    g, d, g_abs, d_abs, k = brute_force(x, u, vol, p, h, n_owned, period=1.0 if boundary == "periodic" else None)
    # Both sides sum at most k non-zero terms (the largest neighbour count) of a few rounded
    # operations each; the pairs outside the support add exact zeros.
    assert k > 10
    tol = 2 * gamma(k + 16, np.float64)
    assert np.all(np.abs(grad - g) <= tol * g_abs)
    assert np.all(np.abs(div - d) <= tol * d_abs)


@pytest.mark.parametrize("dim", (2, 3))
@pytest.mark.parametrize("dtype", (np.float32, np.float64))
@pytest.mark.parametrize("boundary", ("open", "periodic"))
def test_skew_adjoint(dim, dtype, boundary):
    """sum_i V_i u_i . <grad p>_i = -sum_i V_i p_i <div u>_i over all particles (no ghosts).

    Exactly, the two sums are one double sum of V_i V_j (p_j u_i + p_i u_j) . grad_i W_ij, odd in
    i <-> j, so their sum is zero. Computed, each <grad p>_i and <div u>_i carries at most
    gamma_(k+16) times its sum of absolute pair terms (k: the largest neighbour count; each term a
    few rounded operations; candidates outside the support add exact zeros), and NumPy's sums over
    i at most gamma_(n+4) times the sum of absolute values: the bound below. An operator that is
    not the adjoint of the other (here: the gradient of another pressure) breaks it.
    """
    n = 500
    x, u, vol, p, h = make(n, dim, dtype, seed=11)
    cells = cell_list(dim, dtype, h, boundary)
    cells.sort(x, u=u, vol=vol, p=p)
    grad, div = impsph.grad_div(cells, x, u, vol, p, h=h)
    V, U, P, G, D = (a.astype(np.float64) for a in (vol, u, p, grad, div))
    s_grad = np.sum(V * (U * G).sum(1))
    s_div = np.sum(V * P * D)
    _, _, g_abs, d_abs, k = brute_force(x, u, vol, p, h, n, period=1.0 if boundary == "periodic" else None)
    scale = np.sum(V * (np.abs(U) * g_abs).sum(1)) + np.sum(V * np.abs(P) * d_abs)
    bound = gamma(k + 16, dtype) * scale + gamma(n + 4, np.float64) * (
        np.sum(V * np.abs(U * G).sum(1)) + np.sum(V * np.abs(P * D)))
    assert abs(s_grad + s_div) <= bound
    # The bound is far below the sums themselves: a wrong pair would not pass it.
    assert bound < 1e-2 * min(abs(s_grad), abs(s_div))
    g2, _ = impsph.grad_div(cells, x, u, vol, (p * 1.5).astype(dtype), h=h)
    assert abs(np.sum(V * (U * g2.astype(np.float64)).sum(1)) + s_div) > 10 * bound


def test_periodic_positions_are_wrapped():
    x, u, vol, p, h = make(400, 2, np.float64)
    x[:10, 0] += 1.0  # one period out
    cells = cell_list(2, np.float64, h, "periodic")
    cells.sort(x, u=u, vol=vol, p=p)
    assert np.all((x >= 0) & (x < 1))


def test_the_gil_is_released_during_the_sweep():
    x, u, vol, p, h = make(200_000, 2, np.float64)
    cells = cell_list(2, np.float64, h)
    cells.sort(x, u=u, vol=vol, p=p)
    calls = []

    def worker():
        for _ in range(10):
            t0 = time.perf_counter()
            impsph.grad_div(cells, x, u, vol, p, h=h)
            calls.append((t0, time.perf_counter()))

    t = threading.Thread(target=worker)
    stamps = []
    t.start()
    while t.is_alive():
        stamps.append(time.perf_counter())
    t.join()
    stamps = np.array(stamps)
    # Main-thread Python ran while a call was in C++ (with the GIL held it could not).
    inside = sum(int(np.sum((stamps > a) & (stamps < b))) for a, b in calls)
    assert inside > 0


def test_results_do_not_depend_on_the_thread_count():
    script = (
        "import sys, numpy as np; sys.path.insert(0, sys.argv[1]); import impsph;"
        "rng = np.random.default_rng(3); n = 5000;"
        "x = np.asfortranarray(rng.random((n, 2))); u = np.asfortranarray(rng.standard_normal((n, 2)));"
        "vol = np.full(n, 1.0 / n); p = rng.standard_normal(n); h = 1.3 / n ** 0.5;"
        "c = impsph.CellList(2 * h, skin=0.1 * h); c.sort(x, u=u, vol=vol, p=p);"
        "g, d = impsph.grad_div(c, x, u, vol, p, h=h); sys.stdout.write((g.tobytes() + d.tobytes()).hex())")
    outs = {}
    for threads in ("1", "2", "3"):
        env = dict(os.environ, OMP_NUM_THREADS=threads)
        outs[threads] = subprocess.run([sys.executable, "-c", script, os.environ["IMPSPH_PYTHON_DIR"]], env=env,
                                       capture_output=True, text=True, check=True).stdout
    assert outs["1"] == outs["2"] == outs["3"] and len(outs["1"]) > 0


# Bad input: a TypeError or ValueError naming the problem, never a crash.

@pytest.fixture
def sorted2d():
    x, u, vol, p, h = make(200, 2, np.float64)
    cells = cell_list(2, np.float64, h, skin=0.2 * h)
    cells.sort(x, u=u, vol=vol, p=p)
    return cells, x, u, vol, p, h


def test_wrong_dtype(sorted2d):
    cells, x, u, vol, p, h = sorted2d
    with pytest.raises(TypeError, match=r"grad_div: x has dtype float32; expected float64"):
        impsph.grad_div(cells, x.astype(np.float32), u, vol, p, h=h)
    with pytest.raises(TypeError, match=r"grad_div: p has dtype int64; expected float64"):
        impsph.grad_div(cells, x, u, vol, np.zeros(200, dtype=np.int64), h=h)
    with pytest.raises(TypeError, match=r"grad_div: vol must be a NumPy array, got list"):
        impsph.grad_div(cells, x, u, list(vol), p, h=h)
    with pytest.raises(TypeError, match=r"grad_div: u has dtype >f8; expected float64"):
        impsph.grad_div(cells, x, u.astype(">f8"), vol, p, h=h)
    with pytest.raises(TypeError, match=r"CellList.sort: x has dtype float64; expected float32"):
        impsph.CellList(0.1, dtype=np.float32).sort(x)
    with pytest.raises(TypeError, match=r"CellList: dtype must be float32 or float64, got int32"):
        impsph.CellList(0.1, dtype=np.int32)


def test_wrong_shape(sorted2d):
    cells, x, u, vol, p, h = sorted2d
    with pytest.raises(ValueError, match=r"grad_div: x has shape \(200, 3\); expected \(N, 2\)"):
        impsph.grad_div(cells, np.zeros((200, 3), order="F"), u, vol, p, h=h)
    with pytest.raises(ValueError, match=r"grad_div: x has shape \(400,\); expected \(N, 2\)"):
        impsph.grad_div(cells, x.ravel(order="F"), u, vol, p, h=h)
    with pytest.raises(ValueError, match=r"grad_div: vol has shape \(199,\); expected \(200,\)"):
        impsph.grad_div(cells, x, u, vol[:199], p, h=h)
    with pytest.raises(ValueError, match=r"grad_div: p has shape \(200, 1\); expected \(200,\)"):
        impsph.grad_div(cells, x, u, vol, p[:, None], h=h)
    with pytest.raises(ValueError, match=r"grad_div: out\[1\] \(the divergence\) has shape \(10,\); expected \(200,\)"):
        impsph.grad_div(cells, x, u, vol, p, h=h, out=(np.zeros((200, 2), order="F"), np.zeros(10)))
    # Arrays of another particle count than the last sort: the library's own check.
    x2, u2, vol2, p2, _ = make(150, 2, np.float64)
    with pytest.raises(ValueError, match=r"grad_div: the view has 200 owned / 150 total particles but the cell list "
                                         r"was sorted with 200 / 200"):
        impsph.grad_div(cells, x2, u2, vol2, p2, h=h)
    with pytest.raises(ValueError, match=r"CellList: dim must be 2 or 3, got 4"):
        impsph.CellList(0.1, dim=4)


def test_layout(sorted2d):
    cells, x, u, vol, p, h = sorted2d
    with pytest.raises(ValueError, match=r"grad_div: x is in C order: .* must be in Fortran order"):
        impsph.grad_div(cells, np.ascontiguousarray(x), u, vol, p, h=h)
    wide = np.asfortranarray(np.zeros((400, 2)))
    with pytest.raises(ValueError, match=r"grad_div: u is not contiguous"):
        impsph.grad_div(cells, x, wide[::2], vol, p, h=h)
    with pytest.raises(ValueError, match=r"grad_div: p is not contiguous"):
        impsph.grad_div(cells, x, u, vol, np.zeros(400)[::2], h=h)
    buf = np.zeros(200 * 8 + 1, dtype=np.uint8)[1:].view(np.float64)
    with pytest.raises(ValueError, match=r"grad_div: vol is not aligned"):
        impsph.grad_div(cells, x, u, buf, p, h=h)
    ro = x.copy(order="F")
    ro.flags.writeable = False
    with pytest.raises(ValueError, match=r"CellList.sort: x is read-only, but CellList.sort writes into it"):
        cells.sort(ro)
    impsph.grad_div(cells, ro, u, vol, p, h=h)  # inputs may be read-only
    both = np.zeros((200, 3), order="F")
    with pytest.raises(ValueError, match=r"grad_div: out\[0\] and out\[1\] share memory"):
        impsph.grad_div(cells, x, u, vol, p, h=h, out=(both[:, :2], both[:, 1]))
    with pytest.raises(ValueError, match=r"grad_div: p and out\[1\] share memory \(out\[1\] is written\)"):
        impsph.grad_div(cells, x, u, vol, p, h=h, out=(np.zeros((200, 2), order="F"), p))
    with pytest.raises(ValueError, match=r"CellList.sort: vol and p share memory"):
        cells.sort(x, vol=vol, p=vol)


@pytest.mark.skipif(not REFERENCE, reason="the C++ reference program is not built")
def test_nan_position_the_libraries_message():
    x, u, vol, p, h = make(200, 2, np.float64)
    x[17, 1] = np.nan
    expected = run_reference(x, u, vol, p, h, 200, "open", 1.0, "simd")
    assert isinstance(expected, str) and "non-finite position" in expected
    with pytest.raises(ValueError) as e:
        cell_list(2, np.float64, h).sort(x, u=u, vol=vol, p=p)
    assert str(e.value) == expected


def test_nan_after_the_sort(sorted2d):
    cells, x, u, vol, p, h = sorted2d
    x[5, 0] = np.nan
    with pytest.raises(ValueError, match=r"^grad_div: particle 5 has a non-finite position or velocity$"):
        impsph.grad_div(cells, x, u, vol, p, h=h)
    x[5, 0] = 0.5
    p[7] = np.inf
    with pytest.raises(ValueError, match=r"^grad_div: particle 7 has a non-finite pressure$"):
        impsph.grad_div(cells, x, u, vol, p, h=h)


@pytest.mark.skipif(not REFERENCE, reason="the C++ reference program is not built")
@pytest.mark.parametrize("dtype,h", [(np.float64, 0.0), (np.float64, -1.0), (np.float64, 1e-300),
                                     (np.float64, float("nan")), (np.float32, 1e-30), (np.float32, 1e25)])
def test_h_out_of_range_the_libraries_message(dtype, h):
    x, u, vol, p, _ = make(50, 2, dtype)
    expected = run_reference(x, u, vol, p, h, 50, "open", 1.0, "simd")
    assert isinstance(expected, str) and expected.startswith("WendlandC2: smoothing length h")
    cells = impsph.CellList(0.5, dtype=dtype)
    cells.sort(x, u=u, vol=vol, p=p)
    with pytest.raises(ValueError) as e:
        impsph.grad_div(cells, x, u, vol, p, h=h)
    assert str(e.value) == expected


def test_h_beyond_float_range():
    x, u, vol, p, _ = make(50, 2, np.float32)
    cells = impsph.CellList(0.5, dtype=np.float32)
    cells.sort(x, u=u, vol=vol, p=p)
    with pytest.raises(ValueError, match=r"^WendlandC2: smoothing length h must be positive and finite, got inf$"):
        impsph.grad_div(cells, x, u, vol, p, h=1e300)


def test_tight_lists_give_the_same_bits(sorted2d):
    cells, x, u, vol, p, h = sorted2d
    assert cells.list_skin == cells.skin
    full = impsph.grad_div(cells, x, u, vol, p, h=h)
    cells.list_skin = cells.skin / 8
    assert cells.list_skin == pytest.approx(cells.skin / 8)
    assert cells.lists_valid(x)
    tight = impsph.grad_div(cells, x, u, vol, p, h=h)
    assert np.array_equal(tight[0], full[0]) and np.array_equal(tight[1], full[1])
    x[9] += 0.75 * cells.list_skin
    assert cells.still_valid(x) and not cells.lists_valid(x)
    with pytest.raises(ValueError, match=r"^grad_div: particle 9 moved more than list_skin/2 "):
        impsph.grad_div(cells, x, u, vol, p, h=h)
    cells.list_skin = cells.skin
    assert cells.lists_valid(x)
    with pytest.raises(ValueError, match=r"^CellList::set_list_skin: the list skin must be in \[0, skin"):
        cells.list_skin = 2 * cells.skin


def test_the_libraries_checks(sorted2d):
    cells, x, u, vol, p, h = sorted2d
    with pytest.raises(ValueError, match=r"^grad_div: kernel support .* exceeds the cell list radius"):
        impsph.grad_div(cells, x, u, vol, p, h=2 * h)
    vol[3] = 0
    with pytest.raises(ValueError, match=r"^grad_div: particle 3 has a volume <= 0"):
        impsph.grad_div(cells, x, u, vol, p, h=h)
    vol[3] = 1e-3
    x[9] += 0.2 * h
    with pytest.raises(ValueError, match=r"^grad_div: particle 9 moved more than skin/2 .* since the cell list was sorted"):
        impsph.grad_div(cells, x, u, vol, p, h=h)
    assert not cells.still_valid(x)
    impsph.grad_div(cells, x, u, vol, p, h=h, check="structure")  # the caller's guarantee
    with pytest.raises(ValueError, match=r"^CellList::sort: n_owned \(201\) exceeds n_total \(200\)"):
        cells.sort(x, n_owned=201)
    with pytest.raises(ValueError, match=r"^CellList.sort: n_owned must be >= 0, got -1"):
        cells.sort(x, n_owned=-1)
    with pytest.raises(ValueError, match=r"^CellList: radius must be positive and finite, got -1"):
        impsph.CellList(-1.0)
    with pytest.raises(ValueError, match=r"^CellList: axis 0 needs a box lo < hi"):
        impsph.CellList(0.1, boundary="periodic")
    with pytest.raises(ValueError, match=r"^CellList: boundary must be 'open', 'periodic' or 'bounded', got 'wall'"):
        impsph.CellList(0.1, boundary="wall")
    with pytest.raises(ValueError, match=r"^CellList: boundary needs 2 entries \(one per axis\), got 3"):
        impsph.CellList(0.1, boundary=["open"] * 3)
    with pytest.raises(ValueError, match=r"^CellList::build: particle 0 at .* is outside the bounded domain"):
        bounded = impsph.CellList(0.1, boundary="bounded", lo=[0, 0], hi=[0.5, 0.5])
        bounded.sort(np.asfortranarray(np.full((4, 2), 0.9)))


def test_bad_options(sorted2d):
    cells, x, u, vol, p, h = sorted2d
    with pytest.raises(ValueError, match=r"^grad_div: kernel must be 'wendland-c2', got 'cubic'"):
        impsph.grad_div(cells, x, u, vol, p, h=h, kernel="cubic")
    with pytest.raises(ValueError, match=r"^grad_div: path must be 'simd' or 'scalar', got 'gpu'"):
        impsph.grad_div(cells, x, u, vol, p, h=h, path="gpu")
    with pytest.raises(ValueError, match=r"^grad_div: check must be 'full' or 'structure', got 'none'"):
        impsph.grad_div(cells, x, u, vol, p, h=h, check="none")
    with pytest.raises(ValueError, match=r"^unknown SIMD arch 'neon'"):
        impsph.set_simd_arch("neon")


def test_empty_arrays():
    cells = impsph.CellList(0.1)
    x = np.zeros((0, 2), order="F")
    cells.sort(x)
    grad, div = impsph.grad_div(cells, x, x.copy(order="F"), np.zeros(0), np.zeros(0), h=0.05)
    assert grad.shape == (0, 2) and div.shape == (0,)
