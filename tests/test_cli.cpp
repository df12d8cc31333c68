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
  const Result r = impsph("run normal-impact --nx 20 --cfl 10 --scheme symplectic --dt-control fixed --quiet --out " +
                          out.string());
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("diverged at step"), std::string::npos) << r.output;
  // What to change: the message names the options that may help.
  EXPECT_NE(r.output.find("What may help: a smaller --cfl (now 10)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--dt-control adaptive"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("an IMP scheme"), std::string::npos) << r.output;
  const auto j = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(j["status"], "diverged");
  EXPECT_NE(j["message"].get<std::string>().find("What may help"), std::string::npos);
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
                      BadInput{"normal-impact --dt-min 0", "--dt-min"}, BadInput{"normal-impact --dt-min -2", "--dt-min"},
                      BadInput{"normal-impact --cfl 2 --dt-min 3", "--dt-min"},
                      BadInput{"normal-impact --dt-grow-after 0", "--dt-grow-after"},
                      BadInput{"normal-impact --dt-control sometimes", "--dt-control"},
                      BadInput{"normal-impact --nx 20.5", "must be an integer"},
                      BadInput{"normal-impact --nx 20.0", "must be an integer"},
                      // Runs whose step count does not fit, or exceeds --max-steps.
                      BadInput{"normal-impact --nx 20 --t-end 1e18", "imply 1e+19 steps"},
                      BadInput{"normal-impact --nx 20 --cfl 1e-19", "steps"},
                      BadInput{"normal-impact --nx 20 --cfl 1e-9", "imply 3e+10 steps"},
                      BadInput{"normal-impact --nx 20 --cfl 1e-310", "not a usable step"},
                      BadInput{"normal-impact --nx 20 --cfl 5e-324 --steps 3", "not a usable step"},
                      BadInput{"normal-impact --nx 20 --steps 200 --cfl 0.01 --max-steps 100", "--max-steps 100"},
                      BadInput{"normal-impact --max-steps 0", "--max-steps"},
                      BadInput{"normal-impact --max-steps 1e7", "integer"},
                      // Scenes that are numbers no run can work with.
                      BadInput{"normal-impact --nx 20 --hdx 0.01", "no neighbour"},
                      BadInput{"normal-impact --nx 20 --hdx 0.4", "no neighbour"},
                      BadInput{"normal-impact --nx 8 --dim 3 --precision float --hdx 1e-30", "smoothing length"},
                      BadInput{"normal-impact --nx 8 --hdx 1e-300", "smoothing length"},
                      BadInput{"acoustic-wave --mach 1e-300", "sound speed"},
                      BadInput{"normal-impact --mach 1e-300", "--mach at least 2.22e-14"},
                      // Settings the precision cannot resolve (each passed before --energy-bound came):
                      BadInput{"taylor-green --mach 1e-8", "below what double resolves"},
                      BadInput{"normal-impact --precision float --mach 1e-6", "or --precision double"},
                      BadInput{"acoustic-wave --precision float --amplitude 1e-6", "amplitude of at least 1.19e-05"},
                      BadInput{"normal-impact --tol 1e-300", "underflow in double"},
                      BadInput{"normal-impact --precision float --tol 1e-20", "underflow in float"},
                      BadInput{"normal-impact --precision float --tol-max 1e-25", "--tol-max"},
                      BadInput{"normal-impact --tol 1e-300 --dt-min 1e-300 --max-iters 1", "underflow"},
                      BadInput{"normal-impact --tol 1e-100 --dt-min 1e-300", "clock"},
                      BadInput{"normal-impact --energy-bound 0", "--energy-bound"},
                      BadInput{"normal-impact --energy-bound nan", "--energy-bound"},
                      BadInput{"normal-impact --scheme rk4 --allow-unconverged", "applies to the IMP"},
                      // Options that do not apply to the chosen scheme, solver or step control.
                      BadInput{"normal-impact --scheme heun --alpha 0.5", "--alpha applies to the IMP schemes"},
                      BadInput{"normal-impact --scheme symplectic --positions start", "--positions applies"},
                      BadInput{"normal-impact --scheme rk4 --tol 1e-6", "--tol applies"},
                      BadInput{"normal-impact --scheme rk4 --max-iters 5", "--max-iters applies"},
                      BadInput{"normal-impact --scheme heun --solver relax", "--solver applies"},
                      BadInput{"normal-impact --solver anderson --alpha 0.5", "with --solver relax"},
                      BadInput{"normal-impact --solver relax --anderson-depth 4", "with --solver anderson"},
                      BadInput{"normal-impact --scheme heun --anderson-damping 0.5", "--anderson-damping applies"},
                      BadInput{"normal-impact --mindec 1.5", "--relax auto"},
                      BadInput{"normal-impact --solver anderson --relax auto", "--relax applies"},
                      BadInput{"normal-impact --dt-control fixed --dt-grow-after 2", "--dt-control adaptive"},
                      BadInput{"normal-impact --dt-control fixed --dt-goal cheapest", "--dt-control adaptive"},
                      BadInput{"normal-impact --dt-goal fastest", "--dt-goal"},
                      BadInput{"normal-impact --dt-control fixed --dt-min 0.1", "--dt-min applies"},
                      BadInput{"normal-impact --threads 4096", "--threads 4096"},
                      BadInput{"normal-impact --keep-checkpoints -1", "--keep-checkpoints"},
                      BadInput{"normal-impact --solver newton --krylov-dim 0", "--krylov-dim"},
                      BadInput{"normal-impact --krylov-dim 8", "with --solver newton"},
                      BadInput{"normal-impact --scheme rk4 --solver newton", "--solver"},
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
                      // 2 mode would overflow an int and pass the check.
                      BadInput{"acoustic-wave --mode 1073741824", "--mode 1073741824 needs"},
                      BadInput{"acoustic-wave --mode 2147483647", "--mode 2147483647 needs"},
                      // The EOS overflows at any density change: every residual NaN.
                      BadInput{"normal-impact --eos tait --gamma 1e300", "--gamma must be at most 100"},
                      BadInput{"normal-impact --eos tait --gamma 101", "--gamma must be at most 100"},
                      // Options that would change nothing: refused, not ignored.
                      BadInput{"normal-impact --scheme rk4 --log-residuals", "--log-residuals applies to the IMP"},
                      BadInput{"normal-impact --keep-checkpoints 2", "--keep-checkpoints applies to runs with"},
                      BadInput{"normal-impact --rebalance-threshold 0.5", "--rebalance-threshold applies to"},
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

// An IMP that leaves the mid-point rule's domain: the hint names the solver and relaxation.
TEST(Cli, ImpDivergenceNamesTheSolverOptions) {
  const fs::path out = scratch("diverge_imp");
  const Result r = impsph("run normal-impact --nx 20 --cfl 20 --solver relax --max-iters 200 --dt-control fixed --quiet --out " +
                          out.string());
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("--solver anderson"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--alpha closer to 1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--positions start"), std::string::npos) << r.output;
  fs::remove_all(out);
}

// Integers are decimal: a leading zero is not octal.
TEST(Cli, LeadingZeroIsDecimal) {
  const fs::path out = scratch("octal");
  const Result r = impsph("run normal-impact --nx 024 --steps 1 --quiet --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(j["particles"], 576);
  EXPECT_EQ(j["params"]["nx"], 24);
  fs::remove_all(out);
}

// Options left at their defaults never count as given: an explicit scheme runs with the IMP's
// defaults in the configuration.
TEST(Cli, DefaultsOfOtherSchemesAreNotRefused) {
  const fs::path out = scratch("defaults");
  const Result r = impsph("run normal-impact --nx 8 --steps 2 --scheme heun --cfl 0.25 --quiet --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.output;
  fs::remove_all(out);
}

// A diverged fixed point says its residual in a few digits (std::to_string gave six decimals
// after every digit of the integer part: hundreds of digits near 1e300).
TEST(Cli, DivergedResidualIsShort) {
  const fs::path out = scratch("diverged_residual");
  const Result r = impsph("run normal-impact --nx 8 --eos tait --gamma 100 --cfl 2 --solver relax --alpha 0 "
                          "--dt-control fixed --steps 1 --threads 1 --quiet --out " + out.string());
  EXPECT_EQ(r.code, 3) << r.output;
  const std::string key = "diverged (largest residual ";
  const auto at = r.output.find(key);
  ASSERT_NE(at, std::string::npos) << r.output;
  const std::string value = r.output.substr(at + key.size(), r.output.find(')', at) - at - key.size());
  EXPECT_LE(value.size(), 9u) << value;  // %.3g: "1.61e+08"
  EXPECT_GT(std::stod(value), 1e6) << value;  // finite, and past the divergence threshold
  fs::remove_all(out);
}

// Output that cannot be written to stdout is a failure, not exit 0.
TEST(Cli, InfoToAFullDeviceFails) {
  for (const char* args : {"info", "--version", "--help"}) {
    const std::string cmd = std::string(IMPSPH_EXE) + " " + args + " 2>&1 >/dev/full";
    FILE* p = popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    const int status = pclose(p);
    ASSERT_TRUE(WIFEXITED(status)) << args;
    EXPECT_EQ(WEXITSTATUS(status), 1) << args << ": " << out;
    EXPECT_NE(out.find("cannot write the standard output"), std::string::npos) << args << ": " << out;
  }
  EXPECT_EQ(impsph("info").code, 0);
}

// An unknown IMPSPH_SIMD is bad input: said once, before the output directory is touched.
TEST(Cli, UnknownSimdArchIsOneMessage) {
  const fs::path out = scratch("simd");
  for (const std::string& args : {"run normal-impact --nx 8 --steps 1 --quiet --out " + out.string(), std::string("info")}) {
    const Result r = impsph::test::run_impsph(args, "IMPSPH_SIMD=avx9000 ");
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    const std::string msg = "unknown SIMD arch 'avx9000'";
    const auto first = r.output.find(msg);
    EXPECT_NE(first, std::string::npos) << r.output;
    EXPECT_EQ(r.output.find(msg, first + 1), std::string::npos) << args << ": said twice:\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
}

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
