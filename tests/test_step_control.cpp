// Adaptive step control: a step whose fixed point fails is rejected without a trace and retried
// with half the step; the step grows back; below --dt-min the run stops as diverged.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run/run_loop.hpp"
#include "run_impsph.hpp"

namespace {

namespace fs = std::filesystem;
using impsph::test::Result;
using impsph::test::scratch;
using impsph::test::slurp;

// A CSV as rows of fields (header first).
std::vector<std::vector<std::string>> rows(const fs::path& p) {
  std::vector<std::vector<std::string>> out;
  std::ifstream f(p);
  for (std::string line; std::getline(f, line);) {
    std::vector<std::string> r;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) r.push_back(c);
    out.push_back(r);
  }
  return out;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t k = 0; k < header.size(); ++k)
    if (header[k] == name) return k;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

// Relaxation with alpha = 0 converges only below CFL ~0.8 (the map's spectral radius ~1.2 CFL
// must stay below 1), so at a requested CFL of 4 the first attempts fail, and the step that is
// taken is the one of CFL 1 (4 / 2 / 2). Its state must equal a plain CFL 1 step bit for bit:
// the rejected attempts leave nothing behind (dt 4 h/c0 / 4 is h/c0 exactly, powers of two).
TEST(StepControl, RejectedAttemptsLeaveNoTrace) {
  const fs::path a = scratch("adaptive"), b = scratch("fixed");
  const std::string common = "run normal-impact --nx 20 --steps 1 --solver relax --max-iters 50 --quiet ";
  Result r = impsph::test::run_impsph(common + "--cfl 4 --dt-grow-after 100 --out " + a.string());
  ASSERT_EQ(r.code, 0) << r.output;
  r = impsph::test::run_impsph(common + "--cfl 1 --dt-control fixed --out " + b.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto ea = rows(a / "energy.csv"), eb = rows(b / "energy.csv");
  ASSERT_EQ(ea.size(), 3u);
  EXPECT_EQ(ea[2], eb[2]);  // step 1: t, dt, every energy, the powers, iterations, residual
  const auto sa = rows(a / "solver.csv");
  EXPECT_EQ(sa[1][column(sa[0], "rejected")], "2");
  EXPECT_EQ(sa[1][column(sa[0], "converged")], "1");
  const auto j = nlohmann::json::parse(slurp(a / "summary.json"));
  EXPECT_EQ(j["rejected_steps"], 2);
  EXPECT_DOUBLE_EQ(j["dt_min_used"].get<double>(), 1.0);
  fs::remove_all(a);
  fs::remove_all(b);
}

// After --dt-grow-after accepted steps the step doubles, up to the requested CFL and never
// above; every accepted step converged, and the state energy of the new IMP holds to the
// tolerance (1e-8 per step on the residual; 1e-6 over 12 steps leaves a wide margin). At CFL
// 0.75 relaxation needs 18-19 iterations a step: with 18 the first step (from a zero guess)
// fails, the warm-started later ones do not, so the step is cut once and grows back.
TEST(StepControl, StepGrowsBackAndNeverExceedsTheRequestedCfl) {
  const fs::path d = scratch("grow");
  const Result r = impsph::test::run_impsph(
      "run normal-impact --nx 20 --cfl 0.75 --steps 12 --solver relax --dt-grow-after 2 --max-iters 18 --quiet --out " + d.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto s = rows(d / "solver.csv");
  const std::size_t dt_col = column(s[0], "dt"), conv = column(s[0], "converged");
  const double dt_max = 0.75 * (2.0 / 20) / 10.0;  // cfl h / c0: h = 2 dx, c0 = 10
  double smallest = dt_max, largest = 0;
  int rises = 0;
  for (std::size_t k = 1; k < s.size(); ++k) {
    EXPECT_EQ(s[k][conv], "1") << "step " << k;
    const double dt = std::stod(s[k][dt_col]);
    EXPECT_LE(dt, dt_max * (1 + 1e-12));
    smallest = std::min(smallest, dt);
    largest = std::max(largest, dt);
    if (k > 1 && dt > std::stod(s[k - 1][dt_col]) * 1.5) ++rises;
  }
  EXPECT_LT(smallest, dt_max);  // it had to cut
  EXPECT_GT(rises, 0);          // and it grew back
  const auto j = nlohmann::json::parse(slurp(d / "summary.json"));
  EXPECT_EQ(j["unconverged_steps"], 0);
  EXPECT_LT(std::fabs(j["drift_state"].get<double>()), 1e-6);
  EXPECT_LT(j["cfl_mean"].get<double>(), 0.75);
  fs::remove_all(d);
}

// A step that fails even at --dt-min: exit 3, the message says so, the rows before are kept.
TEST(StepControl, BelowTheSmallestStepTheRunStops) {
  const fs::path d = scratch("dtmin");
  const Result r = impsph::test::run_impsph(
      "run normal-impact --nx 20 --cfl 4 --dt-min 2 --solver relax --max-iters 50 --quiet --out " + d.string());
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("--dt-min"), std::string::npos) << r.output;
  const auto j = nlohmann::json::parse(slurp(d / "summary.json"));
  EXPECT_EQ(j["status"], "diverged");
  fs::remove_all(d);
}

// A step longer than the whole run is cut to land on --t-end, adaptive or fixed: the run tries
// it instead of finding "nothing to run" (an end tolerance of 1e-9 of a step of 1e16 h / c0 is
// more than the whole run).
TEST(StepControl, StepLongerThanTheRunLandsOnTheEnd) {
  for (const char* rule : {"adaptive", "fixed"}) {
    const fs::path d = scratch(std::string("huge_cfl_") + rule);
    const Result r = impsph::test::run_impsph("run normal-impact --nx 8 --cfl 1e16 --steps 2 --dt-control " +
                                              std::string(rule) + " --quiet --out " + d.string());
    EXPECT_EQ(r.output.find("nothing to run"), std::string::npos) << rule << ": " << r.output;
    const auto j = nlohmann::json::parse(slurp(d / "summary.json"));
    // Taken, or tried (adaptive: it may fail even cut to what --dt-min allows, and say so).
    EXPECT_GE(j["steps"].get<long>() + j["rejected_steps"].get<long>(), 1) << rule;
    EXPECT_LE(j["t_c0"].get<double>(), 3.0 * (1 + 1e-12)) << rule;  // never past --t-end (3)
    fs::remove_all(d);
  }
}

// The defaults never fail: with nothing but the scene, the CFL and the rule, every run of the
// normal impact (2D nx 20, through t c0 = 3) exits 0 with every step converged, from CFL 0.25 to
// 20, both rules, both --positions. (The full grid, nx 20 and 100 and 3D nx 16, is
// `tools/study.py defaults`; it is too slow for the suite.)
class DefaultsHold : public ::testing::TestWithParam<std::tuple<double, const char*, const char*>> {};

TEST_P(DefaultsHold, ExitZeroAndEveryStepConverged) {
  const auto [cfl, scheme, positions] = GetParam();
  const fs::path d = scratch("defaults");
  std::ostringstream args;
  args << "run normal-impact --nx 20 --cfl " << cfl << " --scheme " << scheme << " --positions " << positions
       << " --threads 1 --quiet --out " << d.string();
  const Result r = impsph::test::run_impsph(args.str());
  ASSERT_EQ(r.code, 0) << args.str() << "\n" << r.output;
  const auto j = nlohmann::json::parse(slurp(d / "summary.json"));
  EXPECT_EQ(j["unconverged_steps"], 0) << args.str();
  EXPECT_EQ(j["status"], "ok");
  EXPECT_DOUBLE_EQ(j["t_c0"].get<double>(), 3.0);
  fs::remove_all(d);
}

INSTANTIATE_TEST_SUITE_P(Grid, DefaultsHold,
                         ::testing::Combine(::testing::Values(0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0),
                                            ::testing::Values("imp-geometric", "imp-arithmetic"),
                                            ::testing::Values("mid", "start")),
                         [](const auto& info) {
                           std::string name = "cfl" + std::to_string(int(std::get<0>(info.param) * 100)) + "_" +
                                              std::get<1>(info.param) + "_" + std::get<2>(info.param);
                           for (char& ch : name)
                             if (ch == '-') ch = '_';
                           return name;
                         });

// Explicit schemes reject a step that ends in a state that is not physical (a density that is
// not positive): RK4 at CFL 5, far beyond its limit, is cut until its steps stay physical. (It
// does not make RK4 accurate there: the energy still grows, so the run ends "suspect"; only the
// IMP keeps it.)
TEST(StepControl, ExplicitSchemesRetryUnphysicalSteps) {
  const fs::path d = scratch("explicit");
  const Result r = impsph::test::run_impsph("run normal-impact --nx 20 --cfl 5 --scheme rk4 --quiet --out " + d.string());
  EXPECT_EQ(r.code, 4) << r.output;
  const auto j = nlohmann::json::parse(slurp(d / "summary.json"));
  EXPECT_EQ(j["status"], "suspect");
  EXPECT_GT(std::fabs(j["drift_state"].get<double>()), 0.1);
  EXPECT_GT(j["rejected_steps"].get<long>(), 0);
  EXPECT_LT(j["cfl_mean"].get<double>(), 5.0);
  fs::remove_all(d);
}

}  // namespace

namespace impsph {
namespace {

// The controller alone: a doubling that is rejected at once doubles the wait before the next
// one (4, 8, 16 accepted steps), an accepted doubling resets it to --dt-grow-after.
TEST(StepControl, FailedDoublingsWaitLongerBeforeTheNext) {
  RunControl rc;
  rc.cfl = 8;
  rc.dt_grow_after = 4;
  StepController c(rc, 8.0, 1.0);
  ASSERT_TRUE(c.reject());  // CFL 8 fails: 4
  // Accepted steps until the controller doubles dt again.
  const auto steps_to_double = [&c] {
    const double before = c.dt();
    int k = 0;
    while (c.dt() == before && k < 1000) {
      c.accept(c.dt());
      ++k;
    }
    return k;
  };
  EXPECT_EQ(steps_to_double(), 4);
  ASSERT_TRUE(c.reject());  // the doubling to 8 fails
  EXPECT_EQ(steps_to_double(), 8);
  ASSERT_TRUE(c.reject());
  EXPECT_EQ(steps_to_double(), 16);
  c.accept(c.dt());  // this doubling holds: the wait is back to 4 (at CFL 8 = the cap: none)
  ASSERT_TRUE(c.reject());  // a later failure of a held step size does not lengthen the wait
  EXPECT_EQ(steps_to_double(), 4);
  // The wait never exceeds 64 --dt-grow-after.
  for (int k = 0; k < 10; ++k) {
    steps_to_double();
    ASSERT_TRUE(c.reject());
  }
  EXPECT_EQ(steps_to_double(), 64 * 4);
}

// Goal cheapest, the controller alone, fed a work per unit time that is least at dt 2 of the
// requested 8 (dt 4 fails at first): it settles at 2, each probe that loses doubles the wait
// before the next, and the reason names the two costs it compared.
TEST(StepControl, CheapestSettlesWhereTheWorkPerTimeIsLeast) {
  RunControl rc;
  rc.cfl = 8;
  rc.dt_grow_after = 2;
  rc.dt_goal = DtGoal::cheapest;
  StepController c(rc, 8.0, 1.0);
  const auto per_time = [](double dt) { return dt == 8 ? 40.0 : dt == 4 ? 30.0 : dt == 2 ? 10.0 : dt == 1 ? 12.0 : 20.0; };
  std::vector<double> taken;
  for (int k = 0; k < 200; ++k) {
    const double dt = c.dt();
    c.accept(dt, per_time(dt) * dt);
    taken.push_back(dt);
  }
  // From 8: probes down (8 -> 4 -> 2 win), then 1 loses; afterwards 2 holds but for probes.
  EXPECT_EQ(taken[0], 8.0);
  EXPECT_EQ(c.dt(), 2.0);
  long at2 = 0;
  std::vector<std::size_t> probes;  // steps away from 2 after it was reached
  bool reached = false;
  for (std::size_t k = 0; k < taken.size(); ++k) {
    reached = reached || taken[k] == 2.0;
    if (taken[k] == 2.0) ++at2;
    else if (reached) probes.push_back(k);
  }
  EXPECT_GT(at2, 180);
  ASSERT_GE(probes.size(), 3u);
  // Each lost probe at least doubles the gap to the next (2, 4, 8, ... steps at 2 in between).
  for (std::size_t q = 2; q < probes.size(); ++q) EXPECT_GE(probes[q] - probes[q - 1], 2 * (probes[q - 1] - probes[q - 2]) - 1);
  EXPECT_NE(c.reason().find("CFL 2 costs 10"), std::string::npos) << c.reason();
}

// A failure halves the step under goal cheapest as under goal largest, and says so.
TEST(StepControl, CheapestStillHalvesAFailedStep) {
  RunControl rc;
  rc.cfl = 8;
  rc.dt_goal = DtGoal::cheapest;
  StepController c(rc, 8.0, 1.0);
  ASSERT_TRUE(c.reject());
  EXPECT_EQ(c.dt(), 4.0);
  EXPECT_NE(c.reason().find("CFL 8 did not converge"), std::string::npos) << c.reason();
}

}  // namespace
}  // namespace impsph
