"""impsph.Simulation: the command's run stepped from Python, compared with the impsph command."""
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

from support import impsph

BUILD = os.environ.get("IMPSPH_BUILD_DIR")
needs_cli = pytest.mark.skipif(not BUILD, reason="IMPSPH_BUILD_DIR is not set")
SMALL = dict(nx=20, quiet=True)


def cli(*args):
    return subprocess.run([os.path.join(BUILD, "driver", "impsph"), "run", *args], capture_output=True, text=True)


def flags(options):
    out = []
    for k, v in options.items():
        out += ["--" + k.replace("_", "-")] + ([] if v is True else [str(v)])
    return out


def read_csv(path):
    with open(path) as f:
        return f.read()


@needs_cli
@pytest.mark.parametrize("settings", [
    dict(scheme="imp-geometric", cfl=2, t_end=0.3),
    dict(scheme="imp-arithmetic", solver="newton", cfl=4, t_end=0.3, dt_control="adaptive"),
    dict(scheme="rk4", cfl=0.5, t_end=0.1),
])
def test_energies_equal_the_command_line_bit_for_bit(tmp_path, settings):
    options = dict(SMALL, **settings)
    r = cli("normal-impact", *flags(options), "--out", str(tmp_path / "cli"))
    assert r.returncode == 0, r.stderr
    with impsph.Simulation("normal-impact", out=str(tmp_path / "py"), **options) as sim:
        sim.run()
        table = sim.energy
        solver = sim.solver
    for name in ("energy.csv", "solver.csv"):
        assert read_csv(tmp_path / "py" / name) == read_csv(tmp_path / "cli" / name), name
    # The arrays are the file's numbers to the last bit (17 digits read back), in the same columns.
    text = read_csv(tmp_path / "cli" / "energy.csv").splitlines()
    assert list(table) == text[0].split(",")
    rows = [line.split(",") for line in text[1:]]
    for c, name in enumerate(table):
        expected = np.array([float(row[c]) for row in rows])
        assert np.array_equal(table[name], expected), name
    assert list(solver) == read_csv(tmp_path / "cli" / "solver.csv").splitlines()[0].split(",")
    # Without an output directory: the same numbers, nothing written.
    sim = impsph.Simulation("normal-impact", **options)
    sim.run()
    for name in table:
        assert np.array_equal(sim.energy[name], table[name]), name
    assert sim.summary["steps"] == len(table["step"]) - 1 == sim.steps
    assert sim.summary["scheme"] == options["scheme"] and "pid" not in sim.summary


def test_stepping_and_run_to_a_time():
    sim = impsph.Simulation(cfl=2, t_end=1, **SMALL)
    assert sim.steps == 0 and sim.time == 0
    sim.step()
    assert sim.steps == 1 and sim.time > 0
    sim.run(steps=2)
    assert sim.steps == 3
    sim.run(t_end=0.9)
    assert sim.finished and abs(sim.time - 0.9) < 1e-12
    with pytest.raises(ValueError, match="at its end"):
        sim.step()
    once = impsph.Simulation(cfl=2, t_end=0.9, **SMALL)
    once.run()
    assert np.array_equal(once.energy["E"], sim.energy["E"])
    assert once.summary["status"] == "running"
    once.close()
    assert once.status == "ok" and once.summary["status"] == "ok"


def test_fields_are_views_onto_the_particles():
    sim = impsph.Simulation(cfl=2, **SMALL)
    f = sim.fields
    assert {"x0", "x1", "u0", "u1", "rho", "m", "id", "p"} <= set(f)
    n = sim.summary["particles"]
    x = f["x0"]
    assert x.shape == (n,) and x.dtype == np.float64 and not x.flags.owndata
    before = x.copy()
    sim.step()
    # The same memory, now holding the state after the step: a view, not a copy.
    again = sim.fields["x0"]
    assert np.shares_memory(x, again) and x.__array_interface__["data"][0] == again.__array_interface__["data"][0]
    assert not np.array_equal(x, before) and np.array_equal(x, again)
    # The state is read-only (the ledger, rollback and checkpoints rely on it); the EOS's p is derived.
    for name in ("x0", "u0", "rho", "m", "id"):
        with pytest.raises(ValueError, match="read-only"):
            f[name][0] = 1
    assert np.all(np.isfinite(f["p"]))
    single = impsph.Simulation(cfl=2, precision="float", **SMALL)
    assert single.fields["rho"].dtype == np.float32


@needs_cli
@pytest.mark.parametrize("options", [
    dict(cfl=-1),
    dict(cfl="abc"),
    dict(scheme="leapfrog"),
    dict(nx=7),
    dict(scheme="rk4", solver="newton"),
    dict(scheme="rk4", alpha=0.5),
    dict(max_steps=0),
    dict(threads=100000),
])
def test_bad_input_is_a_value_error_with_the_command_line_message(tmp_path, options):
    r = cli("normal-impact", *flags(options), "--out", str(tmp_path / "cli"))
    assert r.returncode == 2
    with pytest.raises(ValueError) as e:
        impsph.Simulation("normal-impact", **options)
    assert str(e.value) in r.stderr, (str(e.value), r.stderr)


def test_bad_keywords_and_types():
    with pytest.raises(TypeError, match="unexpected keyword argument 'cfl_number'"):
        impsph.Simulation(cfl_number=2)
    with pytest.raises(TypeError, match="True or False"):
        impsph.Simulation(quiet=1)
    with pytest.raises(TypeError, match="a number or a string"):
        impsph.Simulation(cfl=[1])
    with pytest.raises(TypeError, match="a number or a string"):
        impsph.Simulation(nx=True)
    with pytest.raises(ValueError, match="unknown scene|scene"):
        impsph.Simulation("no-such-scene")
    for option in ("vtk_every", "checkpoint_every"):
        with pytest.raises(ValueError, match="needs an output directory"):
            impsph.Simulation(**{option: 5})
    with pytest.raises(ValueError, match="not both"):
        impsph.Simulation(**SMALL).run(t_end=1, steps=1)
    with pytest.raises(ValueError, match="--t-end"):
        impsph.Simulation(**SMALL).run(t_end=-1)


def test_options_and_help_come_from_the_option_table():
    rows = impsph.Simulation.options()
    by_name = {r["name"]: r for r in rows}
    assert by_name["cfl"]["default"] == "1" and by_name["cfl"]["flag"] == "--cfl"
    assert by_name["solver"]["choices"] == ["relax", "anderson", "newton"]
    assert by_name["t_end"]["group"] == "time"
    for r in rows:
        assert r["name"] in impsph.Simulation.__doc__
    if BUILD:
        help_text = subprocess.run([os.path.join(BUILD, "driver", "impsph"), "run", "--help"], capture_output=True,
                                   text=True).stdout
        for r in rows:
            if r["flag"].startswith("--"):
                assert r["flag"] in help_text


@needs_cli
def test_divergence_raises_diverged_error_with_the_message_and_hint(tmp_path):
    options = dict(SMALL, cfl=10, scheme="symplectic", dt_control="fixed")
    r = cli("normal-impact", *flags(options), "--out", str(tmp_path / "cli"))
    assert r.returncode == 3
    sim = impsph.Simulation("normal-impact", **options)
    with pytest.raises(impsph.DivergedError) as e:
        sim.run()
    assert issubclass(impsph.DivergedError, RuntimeError)
    assert "diverged at step" in str(e.value) and "What may help: a smaller --cfl (now 10)" in str(e.value)
    assert "impsph: " + str(e.value) in r.stderr
    assert sim.status == "diverged" and sim.summary["status"] == "diverged"
    # The state is the last completed step's: finite, and as many rows as steps.
    assert np.all(np.isfinite(sim.fields["x0"])) and len(sim.energy["E"]) == sim.steps + 1
    with pytest.raises(ValueError, match="has ended"):
        sim.step()


def test_ctrl_c_raises_keyboard_interrupt_with_the_step_rolled_back():
    # A long run (many iterations a step): SIGINT arrives inside a step's fixed-point loop.
    options = dict(nx=60, cfl=8, t_end=1000, max_steps=10**9, tol=1e-13, quiet=True)
    sim = impsph.Simulation(**options)
    sim.step()
    sent = []

    def interrupt():
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(1.0, interrupt)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sim.run()
    waited = time.monotonic() - sent[0]
    timer.join()
    assert waited < 1.0, waited
    steps = sim.steps
    assert steps >= 1 and sim.status == "running"
    assert len(sim.energy["step"]) == steps + 1 and sim.energy["step"][-1] == steps
    # The state is exactly that of an uninterrupted run after as many steps.
    fresh = impsph.Simulation(**options)
    fresh.run(steps=steps)
    for name in ("x0", "x1", "u0", "u1", "rho"):
        assert np.array_equal(sim.fields[name], fresh.fields[name]), name
    assert np.array_equal(sim.energy["E"], fresh.energy["E"])
    # And it goes on as if nothing happened.
    sim.step()
    fresh.step()
    assert np.array_equal(sim.fields["x0"], fresh.fields["x0"])


@pytest.mark.parametrize("with_files", [False, True])
def test_checkpoint_and_restart_round_trip(tmp_path, with_files):
    options = dict(SMALL, cfl=2, t_end=1.6)
    whole = impsph.Simulation(**options)
    whole.run()
    extra = dict(out=str(tmp_path / "run")) if with_files else {}
    first = impsph.Simulation(**options, **extra)
    first.run(steps=4)
    path = str(tmp_path / ("run" if with_files else "") / "state.ckpt")
    first.checkpoint(path)
    first.close()
    again = impsph.Simulation.restart(path, **extra)
    assert again.steps == 4 and again.time == whole.energy["t_c0"][4]
    again.run()
    assert again.steps == whole.steps
    for name in ("x0", "x1", "u0", "u1", "rho", "m"):
        assert np.array_equal(again.fields[name], whole.fields[name]), name
    if with_files:
        # The continued table is the uninterrupted run's, byte for byte, as the command's restart.
        assert np.array_equal(again.energy["E"], whole.energy["E"])
    else:
        assert np.array_equal(again.energy["E"], whole.energy["E"][4 + 1:])
    with pytest.raises(ValueError, match="cannot change on --restart"):
        impsph.Simulation.restart(path, cfl=3)
    with pytest.raises(ValueError, match="give no scene"):
        impsph.Simulation.restart(path, scene="normal-impact")
    with pytest.raises(ValueError):
        impsph.Simulation.restart(str(tmp_path / "missing.ckpt"))


def test_compute_releases_the_gil():
    sim = impsph.Simulation(nx=40, cfl=2, t_end=1000, max_steps=10**9, quiet=True)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(1)
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = len(ticks)
    sim.run(steps=20)
    done.set()
    t.join()
    assert len(ticks) - start > 20
