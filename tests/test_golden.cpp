// Behaviour guard: the runs of tests/golden/cases.txt, for every SIMD arch the CPU has, write
// energy.csv, solver.csv and residuals.csv byte for byte equal to the recorded ones. A change
// that alters results on purpose (e.g. a new summation order) regenerates them with record.sh
// and says why in its commit; anything else that trips this test is a regression.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "impsph/operators.hpp"
#include "integrators/settings.hpp"
#include "run_impsph.hpp"

namespace {

namespace fs = std::filesystem;
using impsph::test::scratch;
using impsph::test::slurp;

struct GoldenCase {
  std::string name, args;
  long restart_step = 0;  // > 0: continue from this checkpoint and compare the continuation
};

void PrintTo(const GoldenCase& c, std::ostream* os) { *os << c.name; }

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

// The --scheme of a case's arguments (the default when none is given).
std::string scheme_of(const std::string& args) {
  std::stringstream ss(args);
  std::string scheme = impsph::IntegratorSettings{}.scheme;
  for (std::string w; ss >> w;)
    if (w == "--scheme") ss >> scheme;
  return scheme;
}

std::vector<GoldenCase> read_cases() {
  std::vector<GoldenCase> cases;
  std::ifstream f(fs::path(IMPSPH_GOLDEN_DIR) / "cases.txt");
  for (std::string line; std::getline(f, line);) {
    if (trim(line).empty() || trim(line)[0] == '#') continue;
    std::vector<std::string> parts;
    std::stringstream ss(line);
    for (std::string p; std::getline(ss, p, '|');) parts.push_back(trim(p));
    GoldenCase c{parts.at(0), parts.at(1), parts.size() > 2 ? std::stol(parts[2]) : 0};
    cases.push_back(c);
  }
  return cases;
}

class Golden : public ::testing::TestWithParam<GoldenCase> {};

TEST_P(Golden, TablesMatchByteForByte) {
  if (!IMPSPH_GOLDEN_BUILD) GTEST_SKIP() << "recorded with the portable build; -march=native rounds differently";
  const GoldenCase& c = GetParam();
  for (const std::string& arch : impsph::available_simd_archs()) {
    SCOPED_TRACE("arch " + arch);
    const fs::path expected = fs::path(IMPSPH_GOLDEN_DIR) / arch / c.name;
    ASSERT_TRUE(fs::is_directory(expected)) << expected << " was not recorded";
    const fs::path a = scratch("golden_a_" + c.name), b = scratch("golden_b_" + c.name);
    const std::string env = "IMPSPH_SIMD=" + arch + " ";
    fs::path produced = a;
    // Residuals are the IMP's iterations: an explicit scheme has none, and refuses --log-residuals.
    const bool implicit = impsph::is_implicit(scheme_of(c.args));
    std::string args = "run " + c.args + " --quiet" + (implicit ? " --log-residuals" : "") + " --out " + a.string();
    if (c.restart_step > 0) args += " --checkpoint-every " + std::to_string(c.restart_step);
    auto r = impsph::test::run_impsph(args, env);
    ASSERT_EQ(r.code, 0) << r.output;
    if (c.restart_step > 0) {
      char name[64];
      std::snprintf(name, sizeof name, "checkpoint_%06ld.impsph", c.restart_step);
      r = impsph::test::run_impsph("run --restart " + (a / name).string() + " --quiet --out " + b.string(), env);
      ASSERT_EQ(r.code, 0) << r.output;
      produced = b;
    }
    if (!implicit) {  // the recorded log of an explicit run, if any, holds the header alone
      EXPECT_FALSE(fs::exists(produced / "residuals.csv"));
      if (fs::exists(expected / "residuals.csv")) {
        EXPECT_EQ(slurp(expected / "residuals.csv"), "step,iter,residual\n");
      }
    }
    for (const char* table : {"energy.csv", "solver.csv", "residuals.csv"}) {
      if (!implicit && std::string(table) == "residuals.csv") continue;
      const std::string want = slurp(expected / table), got = slurp(produced / table);
      ASSERT_FALSE(want.empty()) << table;
      EXPECT_TRUE(want == got) << c.name << "/" << table << " differs from the golden file " << (expected / table)
                               << " (see tests/golden/SOURCE)";
    }
    fs::remove_all(a);
    fs::remove_all(b);
  }
}

INSTANTIATE_TEST_SUITE_P(Runs, Golden, ::testing::ValuesIn(read_cases()),
                         [](const ::testing::TestParamInfo<GoldenCase>& info) { return info.param.name; });

}  // namespace
