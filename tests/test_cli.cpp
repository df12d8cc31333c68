// The command line as users and scripts see it: files, headers, keys, exit codes, messages.
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run_impsph.hpp"

namespace {

namespace fs = std::filesystem;
using impsph::test::Result;
using impsph::test::scratch;
using impsph::test::slurp;

Result impsph(const std::string& args) { return impsph::test::run_impsph(args); }

std::string first_line(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);
  return line;
}

std::size_t lines(const fs::path& p) {
  std::ifstream f(p);
  std::size_t n = 0;
  std::string line;
  while (std::getline(f, line)) ++n;
  return n;
}

TEST(Cli, WritesTheDocumentedFiles) {
  const fs::path out = scratch("files");
  const Result r = impsph("run normal-impact --nx 20 --cfl 1 --t-end 1 --log-residuals --vtk-every 5 --quiet --out " +
                          out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(first_line(out / "energy.csv"), "step,t,t_c0,dt,Ek,Ec,E,Ek_int,Ec_int,E_int,Pk,Pc,iters,residual");
  EXPECT_EQ(first_line(out / "residuals.csv"), "step,iter,residual");
  const auto j = nlohmann::json::parse(slurp(out / "summary.json"));
  for (const char* key : {"scheme", "params", "particles", "steps", "sweeps", "wall_s", "drift_state", "drift_int",
                          "max_state_vs_int", "status"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["scheme"], "imp-geometric");
  EXPECT_TRUE(j["params"].is_object());
  EXPECT_EQ(j["particles"], 400);
  const long steps = j["steps"];
  EXPECT_EQ(steps, 10);  // t c0 = 1 at dt c0 = cfl h = 0.1
  EXPECT_EQ(lines(out / "energy.csv"), std::size_t(steps) + 2);  // header, step 0, steps
  EXPECT_GE(j["sweeps"].get<long>(), steps);
  // VTK: a collection over steps 0, 5, 10, each a PolyData file with every particle.
  const std::string pvd = slurp(out / "particles.pvd");
  EXPECT_NE(pvd.find("vtk/particles_000005.vtp"), std::string::npos);
  EXPECT_NE(pvd.find("vtk/particles_000010.vtp"), std::string::npos);
  const std::string vtp = slurp(out / "vtk" / "particles_000010.vtp");
  EXPECT_NE(vtp.find("<VTKFile type=\"PolyData\""), std::string::npos);
  EXPECT_NE(vtp.find("NumberOfPoints=\"400\""), std::string::npos);
  EXPECT_NE(vtp.find("</VTKFile>"), std::string::npos);
  fs::remove_all(out);
}

// A scene with an exact solution writes error.csv (step 0 is the exact state: zero errors), one
// row a step; the normal impact has none and writes none.
TEST(Cli, PeriodicScenesWriteTheirErrors) {
  for (const char* scene :
       {"acoustic-wave --nx 15", "acoustic-wave --nx 12 --dim 3 --eos tait", "taylor-green --nx 16 --eos tait"}) {
    const fs::path out = scratch("errors");
    const Result r = impsph(std::string("run ") + scene + " --steps 3 --quiet --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(first_line(out / "error.csv"), "step,t,t_c0,u_l2,rho_l2") << scene;
    EXPECT_EQ(lines(out / "error.csv"), 5u) << scene;  // header, step 0, 3 steps
    const std::string csv = slurp(out / "error.csv");
    EXPECT_NE(csv.find("\n0,0,0,0.000000000e+00,0.000000000e+00\n"), std::string::npos) << csv;
    fs::remove_all(out);
  }
  const fs::path out = scratch("no_errors");
  ASSERT_EQ(impsph("run normal-impact --nx 8 --steps 1 --quiet --out " + out.string()).code, 0);
  EXPECT_FALSE(fs::exists(out / "error.csv"));
  fs::remove_all(out);
}

// Symplectic at CFL 10 blows up: exit 3, the step in the message, status diverged, and the rows
// written before the divergence are kept.
TEST(Cli, DivergenceIsReported) {
  const fs::path out = scratch("diverge");
  const Result r = impsph("run normal-impact --nx 20 --cfl 10 --scheme symplectic --quiet --out " + out.string());
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("diverged at step"), std::string::npos) << r.output;
  const auto j = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(j["status"], "diverged");
  EXPECT_EQ(lines(out / "energy.csv"), std::size_t(j["steps"].get<long>()) + 2);
  fs::remove_all(out);
}

struct BadInput {
  const char* args;
  const char* mentions;
};

void PrintTo(const BadInput& b, std::ostream* os) { *os << b.args; }

class CliBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(CliBadInput, ExitsWithCode2AndAMessage) {
  const fs::path out = scratch("bad");
  const Result r = impsph(std::string("run ") + GetParam().args + " --quiet --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(GetParam().mentions), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  fs::remove_all(out);
}

INSTANTIATE_TEST_SUITE_P(
    Options, CliBadInput,
    ::testing::Values(BadInput{"normal-impact --nx 7", "--nx"}, BadInput{"normal-impact --nx 0", "--nx"},
                      BadInput{"normal-impact --mach 1.5", "--mach"}, BadInput{"normal-impact --mach 0", "--mach"},
                      BadInput{"normal-impact --cfl -1", "--cfl"}, BadInput{"normal-impact --cfl nan", "--cfl"},
                      BadInput{"normal-impact --t-end 0", "--t-end"}, BadInput{"normal-impact --hdx -2", "--hdx"},
                      BadInput{"normal-impact --scheme euler", "--scheme"},
                      BadInput{"normal-impact --dim 4", "--dim"}, BadInput{"normal-impact --alpha 1", "--alpha"},
                      BadInput{"normal-impact --tol 0", "--tol"}, BadInput{"normal-impact --max-iters 0", "--max-iters"},
                      BadInput{"normal-impact --precision half", "--precision"},
                      BadInput{"normal-impact --nx abc", "--nx"}, BadInput{"normal-impact --frobnicate", "frobnicate"},
                      BadInput{"dam-break", "dam-break"}, BadInput{"normal-impact --threads -1", "--threads"},
                      BadInput{"normal-impact \"\"", "empty"}, BadInput{"normal-impact --mindec \"\"", "empty"},
                      BadInput{"normal-impact --eos ideal-gas", "--eos"},
                      BadInput{"normal-impact --eos tait --gamma 1", "--gamma"},
                      BadInput{"normal-impact --eos tait --gamma 0.5", "--gamma"},
                      BadInput{"normal-impact --eos tait --gamma inf", "--gamma"},
                      BadInput{"normal-impact --eos tait --gamma nan", "--gamma"},
                      BadInput{"normal-impact --gamma 5", "--gamma applies to --eos tait"},
                      BadInput{"acoustic-wave --amplitude 0", "--amplitude"},
                      BadInput{"acoustic-wave --amplitude 0.2", "--amplitude"},
                      BadInput{"acoustic-wave --amplitude -1e-3", "--amplitude"},
                      BadInput{"acoustic-wave --mode 0", "--mode"},
                      BadInput{"acoustic-wave --mode 9 --nx 16", "--mode 9"},
                      BadInput{"acoustic-wave --nx 4", "periodic box"},
                      BadInput{"normal-impact --amplitude 1e-3", "--amplitude applies to the scene acoustic-wave, not normal-impact"},
                      BadInput{"taylor-green --mode 2", "--mode applies to the scene acoustic-wave, not taylor-green"},
                      BadInput{"taylor-green --dim 3", "two-dimensional"},
                      BadInput{"taylor-green --mach 0.6 --eos tait --gamma 20", "no density"}),
    [](const ::testing::TestParamInfo<BadInput>& info) {
      std::string name = info.param.args;
      for (char& ch : name)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return name + "_" + std::to_string(info.index);
    });

TEST(Cli, MissingOutIsBadInput) {
  const Result r = impsph("run normal-impact");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
}

TEST(Cli, UnwritableOutputIsAnError) {
  const fs::path file = scratch("notadir");
  std::ofstream(file.string()) << "x";
  const Result r = impsph("run normal-impact --quiet --out " + (file / "sub").string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("cannot"), std::string::npos) << r.output;
  fs::remove_all(file);
}

}  // namespace
