#!/usr/bin/python3
"""Unit tests of the study tools that need no impsph binary: planning, the relaxation rule, Pareto fronts."""
import os
import stat
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))

from impsph_tools import accuracy, batch, fair, impact, runs, stability  # noqa: E402


class RelaxationRule(unittest.TestCase):
    def test_paper_setting_at_cfl_10(self):
        alpha, cap = batch.relaxation(10)
        self.assertAlmostEqual(alpha, 0.993, places=3)
        self.assertEqual(cap, 1600)

    def test_small_cfl_gets_the_minimum_cap_and_little_relaxation(self):
        alpha, cap = batch.relaxation(0.25)
        self.assertEqual(cap, batch.MIN_ITERS)
        self.assertLess(alpha, 0.1)

    def test_alpha_grows_with_cfl(self):
        alphas = [batch.relaxation(c)[0] for c in (0.5, 1, 2, 5, 10, 20)]
        self.assertEqual(alphas, sorted(alphas))


def fair_row(line, cfl, wall, u, rho, nx=128, floor=0.002, mach=0.01, status="ok"):
    return {"mach": mach, "nx": nx, "line": line, "cfl": cfl, "tol": "", "status": status, "wall_s": wall,
            "sweeps": 1.0, "velocity_error": u, "density_error": rho, "energy_error": 0.0, "floor": floor,
            "below_floor": u < fair.CANCEL * floor}


class FairChoice(unittest.TestCase):
    """study.py fair's "which scheme when": equal accuracy, the floor and the other error."""

    def test_picks_the_cheapest_that_meets_the_target(self):
        rows = [fair_row("rk4", 0.5, 10.0, 0.002, 1.0), fair_row("rk4", 2.5, 2.0, 0.0021, 1.0),
                fair_row("imp schur (positions mid)", 100, 1.0, 0.0025, 1.2),
                fair_row("imp schur (positions mid)", 400, 0.5, 0.02, 1.0)]  # cheapest, misses the target
        nx, best, rk4 = fair.choose(rows, 0.01, 0.01)
        self.assertEqual(nx, 128)
        self.assertEqual((best["line"], best["cfl"]), ("imp schur (positions mid)", 100))
        self.assertEqual(rk4["cfl"], 2.5)

    def test_a_run_below_the_floor_is_never_chosen(self):
        rows = [fair_row("rk4", 0.5, 10.0, 0.002, 1.0), fair_row("rk4", 2.5, 2.0, 0.0021, 1.0),
                fair_row("imp anderson", 5, 1.0, 0.001, 1.0)]  # half the floor: cancellation
        self.assertTrue(rows[2]["below_floor"])
        self.assertEqual(fair.choose(rows, 0.01, 0.01)[1]["line"], "rk4")

    def test_the_other_error_must_stay_within_its_factor(self):
        # The cheap run meets the velocity target but its density error is 10 times that of a run
        # at twice its cost: that run wins.
        rows = [fair_row("rk4", 0.5, 10.0, 0.002, 1.0), fair_row("rk4", 2.5, 2.0, 0.0021, 1.0),
                fair_row("imp schur (positions start)", 400, 0.1, 0.003, 1.0)]
        self.assertEqual(fair.choose(rows, 0.01, 0.01)[1]["line"], "imp schur (positions start)")
        rows[2]["density_error"] = 10.0
        rows.append(fair_row("imp schur (positions mid)", 100, 0.2, 0.0025, 1.0))
        self.assertEqual(fair.choose(rows, 0.01, 0.01)[1]["line"], "imp schur (positions mid)")

    def test_the_resolution_is_the_coarsest_whose_floor_is_a_third_of_the_target(self):
        rows = [fair_row("rk4", 0.5, 1.0, 0.008, 1.0, nx=64, floor=0.008),
                fair_row("rk4", 0.5, 5.0, 0.002, 1.0, nx=128, floor=0.002)]
        self.assertEqual(fair.choose(rows, 0.01, 0.03)[0], 64)   # 0.008 <= 0.03 / 3
        self.assertEqual(fair.choose(rows, 0.01, 0.01)[0], 128)  # 0.008 > 0.01 / 3
        self.assertIsNone(fair.choose(rows, 0.01, 0.003))        # no floor <= 0.001


class PaperSchedule(unittest.TestCase):
    def test_held_and_geometric_schedules_say_what_they_are(self):
        self.assertEqual(impact.schedule_text(0.99, 1.0), "alpha 0.99 held")
        # 1 - alpha = 0.01 x 0.999^1599 = 2.02e-3 at the last of 1600 iterations
        self.assertIn("to 0.998", impact.schedule_text(0.99, 0.999))

    def test_geometric_panel_passes_the_ratio(self):
        args, _ = impact.panel_settings("paper", 10, 1e-8, 1600, 0.99, 0.999)
        self.assertEqual(args[args.index("--relax") + 1], "geometric")
        self.assertEqual(args[args.index("--alpha-ratio") + 1], 0.999)
        args, _ = impact.panel_settings("paper", 10, 1e-8, 1600, 0.99)
        self.assertEqual(args[args.index("--relax") + 1], "fixed")
        self.assertNotIn("--alpha-ratio", args)


class BadStudyInput(unittest.TestCase):
    """study.py refuses what the driver would refuse before any run starts: exit 2 and the reason."""

    def study(self, *args):
        import subprocess
        tool = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "study.py")
        return subprocess.run([sys.executable, tool, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)

    def test_alpha_ratio_outside_its_range(self):
        with tempfile.TemporaryDirectory() as out:
            for bad in ("-1", "0", "1.5"):
                proc = self.study("impact", "--out", out, "--alpha-ratio", bad)
                self.assertEqual(proc.returncode, 2, bad)
                self.assertIn("--alpha-ratio: must be in (0, 1]", proc.stderr)
                self.assertFalse(os.path.exists(os.path.join(out, "paper")))  # nothing ran

    def test_unknown_panel(self):
        with tempfile.TemporaryDirectory() as out:
            proc = self.study("impact", "--out", out, "--panels", "converged,nope")
            self.assertEqual(proc.returncode, 2)
            self.assertIn("unknown panel nope", proc.stderr)


class Planning(unittest.TestCase):
    def test_stability_plan_covers_every_line_and_cfl(self):
        lines = batch.study_lines(["rk4", "imp-geometric"], anderson=True, start_positions=True, adaptive=True)
        self.assertEqual(lines, [batch.Line("rk4"), batch.Line("imp-geometric", "relax"), batch.ANDERSON,
                                 batch.START_POSITIONS, batch.ANDERSON_START, batch.defaults_line("rk4"),
                                 batch.DEFAULTS, batch.defaults_line("imp-geometric", "start")])
        specs = stability.plan(lines, [0.5, 5], 1e-8)
        self.assertEqual(len(specs), 8 * 2)
        self.assertEqual(len({s.name for s in specs}), len(specs))

    def test_accuracy_plan_has_reference_and_imp_sweeps(self):
        lines = batch.study_lines(["rk4", "imp-geometric"], anderson=False)
        specs = accuracy.plan(lines, [0.5, 2], [1e-4, 1e-6], [0.2, 1.0], [10, 20, 40], 5.0, 0.05)
        self.assertEqual(specs[0].name, accuracy.REFERENCE)
        series = [s.series for s in specs if s.line.scheme == "imp-geometric"]
        self.assertEqual((series.count("cfl"), series.count("tol"), series.count("iters")), (2, 4, 3))
        self.assertEqual(len({s.name for s in specs}), len(specs))

    def test_driver_arguments_per_solver(self):
        relax = batch.imp_run("a", batch.Line("imp-geometric", "relax"), 2.0, 1e-6)
        args = [str(a) for a in batch.driver_args(relax, 20, 1.0)]
        self.assertIn("--alpha", args)
        self.assertEqual(args[args.index("--max-iters") + 1], str(relax.max_iters))
        anderson = batch.imp_run("b", batch.ANDERSON, 2.0, 1e-6)
        args = [str(a) for a in batch.driver_args(anderson, 20, 1.0, vtk_every=7)]
        self.assertEqual(args[args.index("--solver") + 1], "anderson")
        self.assertNotIn("--alpha", args)
        self.assertEqual(args[args.index("--vtk-every") + 1], "7")
        start = batch.Run("c", batch.START_POSITIONS, 1.0, tol=1e-8, max_iters=50, alpha=0.5)
        args = [str(a) for a in batch.driver_args(start, 20, 1.0)]
        self.assertEqual(args[args.index("--positions") + 1], "start")
        explicit = [str(a) for a in batch.driver_args(batch.Run("d", batch.Line("rk4"), 1.0), 20, 1.0)]
        self.assertNotIn("--tol", explicit)
        self.assertEqual(explicit[explicit.index("--dt-control") + 1], "fixed")
        # The defaults line: adaptive steps and the driver's cap (no --max-iters), the study's tolerance.
        defaults = [str(a) for a in batch.driver_args(batch.imp_run("e", batch.DEFAULTS, 10.0, 1e-8), 20, 1.0)]
        self.assertEqual(defaults[defaults.index("--dt-control") + 1], "adaptive")
        self.assertEqual(defaults[defaults.index("--solver") + 1], "anderson")
        self.assertNotIn("--max-iters", defaults)
        self.assertEqual(defaults[defaults.index("--tol") + 1], "1e-08")


class WhichSchemeWhen(unittest.TestCase):
    @staticmethod
    def row(line, cfl, sweeps, vel, energy, rho=0.1):
        return {"line": line, "scheme": line.scheme, "solver": line.solver, "cfl": cfl, "tol": 1e-8,
                "status": "ok", "sweeps": sweeps, "sweeps_per_t_c0": sweeps / 2.0, "wall_per_t_c0": sweeps / 1e3,
                "velocity_l2": vel, "density_l2": rho, "energy_error": energy, "cfl_mean": cfl,
                "dt_control": line.dt_control}

    def test_cheapest_per_target_and_ratio_to_the_next_scheme(self):
        rk4, imp, imp_adaptive = batch.Line("rk4"), batch.ANDERSON, batch.DEFAULTS
        rows = [self.row(rk4, 0.5, 100, 5e-3, 1e-4), self.row(rk4, 1.0, 50, 2e-2, 1e-3),
                self.row(imp, 5.0, 40, 3e-2, 1e-9), self.row(imp_adaptive, 10.0, 30, 8e-3, 1e-9)]
        table = accuracy.which_scheme_when([("taylor-green", 0.01, rows)]).splitlines()
        velocity = next(t for t in table if "velocity" in t)
        energy = next(t for t in table if "state-energy" in t)
        # 1 % velocity: the adaptive IMP (30 sweeps) beats rk4 at CFL 0.5 (100): 3.3x.
        self.assertIn("imp-geometric + anderson, adaptive at CFL 10", velocity)
        self.assertIn("rk4 at CFL 0.5", velocity)
        self.assertIn("3.3x", velocity)
        # 1e-6 energy: only the IMP reaches it; its two lines are one scheme, so no other scheme.
        self.assertIn("no other scheme", energy)
        self.assertIn("| 15 |", energy)  # 30 sweeps over t c0 = 2

    def test_a_run_below_the_floor_or_off_in_its_other_errors_is_not_chosen(self):
        rk4, imp, start = batch.Line("rk4"), batch.ANDERSON, batch.ANDERSON_START
        rows = [self.row(rk4, 0.5, 100, 5e-3, 1e-4), self.row(rk4, 1.0, 50, 5.1e-3, 1e-4),
                self.row(imp, 5.0, 20, 2e-3, 1e-9),                 # below 0.9 x the floor 5e-3: cancellation
                self.row(imp, 2.0, 40, 6e-3, 1e-9),
                self.row(start, 10.0, 10, 0.5, 1e-9, rho=2.0)]      # conserves, but far off the flow
        table = accuracy.which_scheme_when([("taylor-green", 0.01, rows)]).splitlines()
        velocity = next(t for t in table if "velocity error <=" in t)
        energy = next(t for t in table if "state-energy" in t)
        self.assertIn("| imp-geometric + anderson at CFL 2, tol 1e-08 |", velocity)  # not CFL 5's cancellation
        self.assertIn("| 0.005 |", velocity)  # the floor, shown
        # The energy target: the start-positions run is cheapest but 100 times off in velocity and 20
        # times in density against the runs at about its cost.
        self.assertIn("| imp-geometric + anderson at CFL 2, tol 1e-08 |", energy)
        # On the normal impact (an rk4 reference, no exact solution) there is no floor: the same
        # rows put the IMP at CFL 5 first.
        impact = accuracy.which_scheme_when([("normal-impact", 0.01, rows)]).splitlines()
        self.assertIn("| imp-geometric + anderson at CFL 5, tol 1e-08 |", next(t for t in impact if "velocity error <=" in t))


class AndersonDetection(unittest.TestCase):
    def fake_binary(self, directory, help_text):
        path = os.path.join(directory, "impsph")
        with open(path, "w") as f:
            f.write(f"#!/bin/sh\ncat <<'END'\n{help_text}\nEND\n")
        os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR)
        return path

    def test_detects_the_solver_from_the_help(self):
        with tempfile.TemporaryDirectory() as d:
            self.assertTrue(batch.has_anderson(self.fake_binary(d, "--solver {relax|anderson}\n--anderson-depth M")))
        with tempfile.TemporaryDirectory() as d:
            self.assertFalse(batch.has_anderson(self.fake_binary(d, "--solver {relax}")))


class Scenes(unittest.TestCase):
    """The scene is a parameter of every run (the normal impact unless given)."""

    def fake_binary(self, directory):
        # Records its arguments and writes the summary a run leaves; `run --help` lists three scenes.
        path = os.path.join(directory, "impsph")
        with open(path, "w") as f:
            f.write("#!/bin/sh\n"
                    "if [ \"$2\" = --help ]; then\n"
                    "  printf '  Positionals:\\n    scene {normal-impact|acoustic-wave|taylor-green}=normal-impact\\n'\n"
                    "  exit 0\nfi\n"
                    f"echo \"$@\" > {directory}/args\n"
                    "while [ $# -gt 0 ]; do if [ \"$1\" = --out ]; then mkdir -p \"$2\"; "
                    "echo '{\"status\": \"ok\", \"steps\": 1, \"sweeps\": 1}' > \"$2/summary.json\"; fi; shift; done\n")
        os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR)
        return path

    def recorded(self, directory):
        with open(os.path.join(directory, "args")) as f:
            return f.read().split()

    def test_runs_take_the_scene_positionally(self):
        with tempfile.TemporaryDirectory() as d:
            exe = self.fake_binary(d)
            code, summary = runs.run(exe, os.path.join(d, "a"), ["--nx", 8])
            self.assertEqual((code, summary["status"]), (0, "ok"))
            self.assertEqual(self.recorded(d)[:4], ["run", "normal-impact", "--nx", "8"])
            runs.run(exe, os.path.join(d, "b"), ["--nx", 8], scene="acoustic-wave")
            self.assertEqual(self.recorded(d)[:2], ["run", "acoustic-wave"])
            run = batch.Run("r", batch.Line("rk4"), 0.5)
            batch.run_all(exe, d, [run], 1, 12, 0.5, log=lambda *_: None, scene="taylor-green")
            self.assertEqual(self.recorded(d)[:2], ["run", "taylor-green"])

    def test_scene_names_come_from_the_help(self):
        with tempfile.TemporaryDirectory() as d:
            self.assertEqual(runs.scene_names(self.fake_binary(d)), ["normal-impact", "acoustic-wave", "taylor-green"])


class ParetoFront(unittest.TestCase):
    def test_keeps_only_points_no_cheaper_point_beats(self):
        points = [(10, 1.0), (20, 2.0), (30, 0.1), (5, 3.0), (40, 0.1), (50, 0.01)]
        self.assertEqual(accuracy.pareto_front(points), [(5, 3.0), (10, 1.0), (30, 0.1), (50, 0.01)])

    def test_empty(self):
        self.assertEqual(accuracy.pareto_front([]), [])


if __name__ == "__main__":
    unittest.main()
