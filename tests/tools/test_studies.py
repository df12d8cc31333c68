#!/usr/bin/python3
"""End-to-end tests of `study.py accuracy` and `study.py stability` on tiny inputs (tools, not physics).

The impsph binary comes from the IMPSPH environment variable.
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools")
sys.path.insert(0, TOOLS)

from impsph_tools import accuracy, batch, defaults, dispersion, runs, scaling, stability  # noqa: E402

BINARY = os.environ.get("IMPSPH", "")
TINY = ["--nx", "8", "--t-end", "0.5", "--schemes", "rk4,imp-geometric", "--cfls", "0.5,8"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def study(*args):
    proc = subprocess.run([sys.executable, os.path.join(TOOLS, "study.py"), "--impsph", BINARY, *args],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if proc.returncode != 0:
        raise AssertionError(f"study.py {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}")
    return proc.stdout


def read_rows(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


@unittest.skipUnless(BINARY and os.path.exists(BINARY), "set IMPSPH to the impsph binary")
class Studies(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.out = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def assert_png(self, name):
        with open(os.path.join(self.out, name), "rb") as f:
            self.assertEqual(f.read(8), PNG_MAGIC, name)

    def test_stability_writes_the_map(self):
        study("stability", "--out", self.out, "--jobs", "2", *TINY)
        header, rows = read_rows(os.path.join(self.out, "stability.csv"))
        self.assertEqual(header, stability.CSV_HEADER)
        # rk4, imp-geometric, its start-positions variant (+ anderson with mid and with start positions,
        # and the driver's defaults, adaptive, for rk4 and the new IMP with both positions)
        lines = 3 + 5 * batch.has_anderson(BINARY)
        self.assertEqual(len(rows), lines * 2)
        for r in rows:  # stable: exit 0; conserving: ended within 1e-6 of E0; holds: both, all converged
            stable = r["status"] == "ok"
            conserving = r["status"] in runs.FINISHED and abs(float(r["drift_state"])) <= stability.CONSERVE_DRIFT
            self.assertEqual(r["stable"] == "True", stable, r)
            self.assertEqual(r["conserving"] == "True", conserving, r)
            self.assertEqual(r["holds"] == "True", stable and conserving and int(r["unconverged_steps"]) == 0, r)
        # The two marks differ somewhere: an explicit scheme is stable at a small CFL without conserving.
        self.assertTrue(any(r["stable"] == "True" and r["conserving"] == "False" for r in rows))
        # Adaptive rk4 at CFL 8 does not diverge: its step is cut (far) below the requested CFL (its
        # energy may still leave --energy-bound: "suspect" is a run that reached its end).
        if batch.has_anderson(BINARY):
            cut = next(r for r in rows if r["scheme"] == "rk4, adaptive" and float(r["cfl"]) == 8)
            self.assertIn(cut["status"], runs.FINISHED)
            self.assertLess(float(cut["cfl_mean"]), 8)
        self.assertTrue(all(r["status"] in runs.FINISHED + ("diverged",) for r in rows))
        rk4 = {float(r["cfl"]): r for r in rows if r["scheme"] == "rk4"}
        self.assertEqual(float(rk4[0.5]["t_c0_end"]), 0.5)
        self.assert_png("stability.png")
        self.assertTrue(os.path.exists(os.path.join(self.out, "stability.md")))

    def test_stability_of_another_scene(self):
        study("stability", "acoustic-wave", "--out", self.out, *TINY[2:], "--nx", "12")
        header, rows = read_rows(os.path.join(self.out, "stability.csv"))
        self.assertEqual(header, stability.CSV_HEADER)
        with open(os.path.join(self.out, "runs", "rk4_cfl0.5", "summary.json")) as f:
            self.assertEqual(json.load(f)["params"]["scene"], "acoustic-wave")
        self.assertTrue(os.path.exists(os.path.join(self.out, "runs", "rk4_cfl0.5", "error.csv")))
        with open(os.path.join(self.out, "stability.md")) as f:
            self.assertIn("acoustic-wave", f.read())

    def test_unknown_scene_is_refused(self):
        proc = subprocess.run([sys.executable, os.path.join(TOOLS, "study.py"), "--impsph", BINARY, "stability",
                               "dam-break", "--out", self.out], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True)
        self.assertEqual(proc.returncode, 2)
        self.assertIn("unknown scene 'dam-break'", proc.stdout)

    def test_accuracy_writes_the_table_and_charts(self):
        study("accuracy", "--out", self.out, "--tols", "1e-4", "--tol-cfls", "1", "--iter-caps", "10",
              "--reference-cfl", "0.25",
              *TINY)
        header, rows = read_rows(os.path.join(self.out, "accuracy.csv"))
        self.assertEqual(header, accuracy.CSV_HEADER)
        imp_rows = 2 + 1 + 1  # CFL sweep, tolerance sweep, cap sweep
        imp_lines = 2 + 2 * batch.has_anderson(BINARY)  # relax and (anderson) with mid and start positions
        # The adaptive lines (rk4; the new IMP's defaults with both positions) have no cap sweep.
        adaptive_rows = (2 + 2 * (2 + 1)) * batch.has_anderson(BINARY)
        self.assertEqual(len(rows), 2 + imp_rows * imp_lines + adaptive_rows)
        for r in rows:
            finite = all(math.isfinite(float(r[k])) for k in ("velocity_l2", "density_l2"))
            self.assertEqual(finite, r["status"] in runs.FINISHED, r)  # errors of every run that reached the end
        for name in ("accuracy_energy.png", "accuracy_fields.png"):
            self.assert_png(name)

    def test_accuracy_over_scenes_and_machs(self):
        study("accuracy", "--out", self.out, "--nx", "10", "--scenes", "acoustic-wave,taylor-green",
              "--machs", "0.1,0.05", "--t-flow", "0.02", "--schemes", "rk4,imp-geometric", "--cfls", "0.5",
              "--tols", "1e-6", "--tol-cfls", "1", "--iter-caps", "10", "--no-start-positions", "--jobs", "2")
        for scene in ("acoustic-wave", "taylor-green"):
            for mach, t_c0 in (("0.1", 0.2), ("0.05", 0.4)):  # t c0 = t-flow / Ma
                _, rows = read_rows(os.path.join(self.out, f"{scene}_ma{mach}", "accuracy.csv"))
                ok = [r for r in rows if r["status"] == "ok"]
                self.assertTrue(ok)
                for r in ok:  # errors from the exact solution, cost per t c0
                    self.assertTrue(math.isfinite(float(r["velocity_l2"])), r)
                    self.assertAlmostEqual(float(r["sweeps_per_t_c0"]) * t_c0, float(r["sweeps"]), places=6)
        with open(os.path.join(self.out, "which_scheme.md")) as f:
            table = f.read()
        self.assertEqual(table.count("| acoustic-wave | 0.05 |"), 2)  # both targets
        self.assertEqual(table.count("| taylor-green | 0.1 |"), 2)

    def test_dispersion_of_the_imp_follows_its_theory(self):
        study("dispersion", "--out", self.out, "--nx", "12", "--cfls", "1,10", "--jobs", "2")
        header, rows = read_rows(os.path.join(self.out, "dispersion.csv"))
        self.assertEqual(header, dispersion.CSV_HEADER)
        imp = [r for r in rows if r["scheme"] == "imp-geometric"]
        self.assertEqual(len(imp), 2)
        for r in imp:
            # The rule's factor is exact for the linear wave: what is left is the wave's nonlinearity,
            # O(A^2) = 1e-6 at amplitude 1e-3, and the 1e-11 tolerance.
            self.assertAlmostEqual(float(r["phase_speed"]), float(r["theory_phase_speed_imp"]), delta=1e-4)
            self.assertAlmostEqual(float(r["amplitude_per_period"]), 1.0, delta=1e-4)
        rk4 = next(r for r in rows if r["scheme"] == "rk4" and float(r["cfl"]) == 1)
        self.assertLess(float(rk4["amplitude_per_period"]), 1 - 1e-4)  # rk4 damps the wave
        self.assert_png("dispersion.png")

    def test_scaling_never_scales_a_short_run(self):
        study("scaling", "--out", self.out, "--sizes", "2:12:0.5,2:16:3", "--threads", "1")
        header, rows = read_rows(os.path.join(self.out, "time_to_solution.csv"))
        self.assertEqual(header, scaling.CSV_HEADER)
        self.assertEqual([int(r["particles"]) for r in rows], [144, 256])
        short, full = rows
        self.assertEqual(float(short["t_c0"]), 0.5)  # stopped where it was asked to: no figure "to the end"
        self.assertEqual((short["wall_to_end_s"], short["sweeps_to_end"], short["scaled_to"]), ("", "", ""))
        self.assertEqual(float(full["wall_to_end_s"]), float(full["wall_s"]))  # its own time, measured
        self.assertEqual(float(full["sweeps_to_end"]), float(full["sweeps"]))
        with open(os.path.join(self.out, "time_to_solution.md")) as f:
            self.assertIn("0.5 (only this far)", f.read())
        self.assert_png("time_to_solution.png")

    def test_defaults_grid_reports_every_cell(self):
        study("defaults", "--out", self.out, "--cfls", "1,20", "--grid-sizes", "2:12", "--jobs", "2",
              "--candidate", "defaults=", "--candidate", "relax-alpha0=--solver relax --max-iters 5")
        header, rows = read_rows(os.path.join(self.out, "defaults.csv"))
        self.assertEqual(header, defaults.CSV_HEADER)
        self.assertEqual(len(rows), 2 * 2 * 2 * 2)  # candidates x CFLs x rules x positions
        mine = [r for r in rows if r["candidate"] == "defaults"]
        self.assertTrue(all(r["passes"] == "True" for r in mine), mine)
        # Plain relaxation with 5 iterations cannot converge at CFL 20: it fails somewhere.
        self.assertIn("False", [r["passes"] for r in rows if r["candidate"] == "relax-alpha0"])

    def test_impact_draws_both_panels_and_checks_its_claims(self):
        text = study("impact", "--out", self.out, "--nx", "12", "--iters", "30", "--t-end", "0.5", "--threads", "1")
        for panel in ("converged", "paper"):
            for scheme in ("imp-geometric", "imp-arithmetic"):
                self.assertTrue(os.path.exists(os.path.join(self.out, panel, scheme, "residuals.csv")))
        self.assertEqual(text.count("holds: "), 3, text)  # exit 0: every claim held
        for name in ("fig1_residual.png", "fig2_energy.png", "energies.png"):
            self.assert_png(name)

    def test_aquagpusph_preset_runs_the_paper_panel_at_its_settings(self):
        study("impact", "--preset", "aquagpusph", "--out", self.out, "--nx", "12", "--iters", "5", "--t-end", "0.5")
        self.assertFalse(os.path.exists(os.path.join(self.out, "converged")))
        with open(os.path.join(self.out, "paper", "imp-geometric", "summary.json")) as f:
            params = json.load(f)["params"]
        self.assertEqual((params["hdx"], params["mach"], params["positions"]), (4.0, 0.01, "start"))
        self.assertEqual((params["solver"], params["alpha"], params["max_iters"]), ("relax", 0.99, 5))

    def test_vtp_reader_matches_the_run(self):
        for precision, dtype in (("double", "float64"), ("float", "float32")):
            d = os.path.join(self.out, precision)
            subprocess.run([BINARY, "run", "normal-impact", "--nx", "6", "--steps", "2", "--vtk-every", "2",
                            "--precision", precision, "--quiet", "--out", d], check=True)
            a = accuracy.read_vtp(os.path.join(d, "vtk", "particles_000002.vtp"))
            self.assertEqual(a["velocity"].shape, (36, 3))
            self.assertEqual(a["Points"].shape, (36, 3))
            self.assertEqual(a["density"].dtype.name, dtype)
            self.assertEqual(list(a["id"]), list(range(36)))
            self.assertTrue(all(abs(v) < 2 for v in a["velocity"][:, 1]))


if __name__ == "__main__":
    unittest.main()
