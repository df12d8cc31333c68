// Reliability: restarts that continue bit for bit, runs that do not depend on the thread count,
// and parsers (command line, checkpoints) that answer hostile input with a clean error.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "io/checkpoint.hpp"
#include "app/cli.hpp"
#include "run_impsph.hpp"
#include "app/simulation.hpp"

namespace {

namespace fs = std::filesystem;

int impsph(const std::string& args, std::string* output = nullptr) {
  const impsph::test::Result r = impsph::test::run_impsph(args);
  if (output) *output = r.output;
  return r.code;
}

using impsph::test::scratch;
using impsph::test::slurp;

struct SchemeCase {
  const char* name;
  const char* args;
};

void PrintTo(const SchemeCase& c, std::ostream* os) { *os << c.name; }

class Restart : public ::testing::TestWithParam<SchemeCase> {};

// Run 24 steps with a checkpoint every 8; restart from step 8 into another directory: every
// table (energy, solver, residuals, and a scene's errors) must equal the uninterrupted run's
// byte for byte.
TEST_P(Restart, ContinuesBitForBit) {
  const fs::path full = scratch(std::string("full_") + GetParam().name);
  const fs::path again = scratch(std::string("again_") + GetParam().name);
  const std::string common = std::string("--steps 24 --log-residuals --quiet ") + GetParam().args;
  ASSERT_EQ(impsph("run " + common + " --checkpoint-every 8 --out " + full.string()), 0);
  ASSERT_TRUE(fs::exists(full / "checkpoint_000008.impsph"));
  std::string log;
  ASSERT_EQ(impsph("run --restart " + (full / "checkpoint_000008.impsph").string() + " --out " + again.string(), &log),
            0)
      << log;
  for (const char* f : {"energy.csv", "solver.csv", "residuals.csv", "error.csv"}) {
    if (std::string(f) == "error.csv" && !fs::exists(full / f)) continue;  // a scene without an exact solution
    const std::string a = slurp(full / f), b = slurp(again / f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_EQ(a, b) << f << " differs after the restart";
  }
  fs::remove_all(full);
  fs::remove_all(again);
}

INSTANTIATE_TEST_SUITE_P(
    Schemes, Restart,
    ::testing::Values(
        SchemeCase{"imp_geometric", "normal-impact --nx 20 --scheme imp-geometric --cfl 1 --tol 1e-10"},
        SchemeCase{"imp_arithmetic", "normal-impact --nx 20 --scheme imp-arithmetic --cfl 1 --tol 1e-10"},
        SchemeCase{"imp_anderson", "normal-impact --nx 20 --scheme imp-geometric --solver anderson --cfl 3 --tol 1e-10"},
        SchemeCase{"imp_auto_relax",
                   "normal-impact --nx 20 --scheme imp-geometric --relax auto --alpha 0.5 --mindec 1.5 --cfl 2"},
        SchemeCase{"symplectic", "normal-impact --nx 20 --scheme symplectic --cfl 0.2"},
        SchemeCase{"heun", "normal-impact --nx 20 --scheme heun --cfl 0.2"},
        SchemeCase{"rk4", "normal-impact --nx 20 --scheme rk4 --cfl 0.2"},
        SchemeCase{"float_3d", "normal-impact --dim 3 --nx 8 --precision float --cfl 1 --tol 1e-6"},
        SchemeCase{"tait", "normal-impact --nx 20 --eos tait --gamma 5 --cfl 1 --tol 1e-10"},
        SchemeCase{"acoustic_wave", "acoustic-wave --nx 17 --amplitude 0.01 --mode 2 --solver anderson --cfl 4 --tol 1e-10 --t-end 20"},
        SchemeCase{"acoustic_wave_3d_float", "acoustic-wave --dim 3 --nx 10 --precision float --cfl 1 --tol 1e-6"},
        SchemeCase{"taylor_green", "taylor-green --nx 20 --cfl 1 --tol 1e-10 --eos tait"},
        SchemeCase{"taylor_green_rk4", "taylor-green --nx 20 --scheme rk4 --cfl 0.5"}),
    [](const ::testing::TestParamInfo<SchemeCase>& info) { return std::string(info.param.name); });

// The same run on 1 and 2 threads writes the same energy.csv (and error.csv), byte for byte.
TEST(Determinism, EnergyTableDoesNotDependOnThreads) {
  for (const char* args : {"normal-impact --scheme imp-geometric --cfl 2 --alpha 0.5 --tol 1e-10",
                           "normal-impact --scheme imp-geometric --solver anderson --cfl 5 --tol 1e-8",
                           "normal-impact --scheme rk4 --cfl 0.2", "acoustic-wave --solver anderson --cfl 3 --tol 1e-10",
                           "taylor-green --cfl 2 --alpha 0.5 --tol 1e-10"}) {
    const fs::path one = scratch("t1"), two = scratch("t2");
    const std::string common = std::string("run ") + args + " --nx 24 --steps 12 --quiet";
    ASSERT_EQ(impsph(common + " --threads 1 --out " + one.string()), 0);
    ASSERT_EQ(impsph(common + " --threads 2 --out " + two.string()), 0);
    EXPECT_EQ(slurp(one / "energy.csv"), slurp(two / "energy.csv")) << args;
    EXPECT_EQ(slurp(one / "error.csv"), slurp(two / "error.csv")) << args;
    fs::remove_all(one);
    fs::remove_all(two);
  }
}

// A valid checkpoint to corrupt, written by a short run.
const std::string& valid_checkpoint() {
  static const std::string bytes = [] {
    const fs::path d = scratch("ck");
    impsph("run normal-impact --nx 8 --steps 2 --checkpoint-every 2 --quiet --out " + d.string());
    std::string b = slurp(d / "checkpoint_000002.impsph");
    fs::remove_all(d);
    return b;
  }();
  return bytes;
}

TEST(Checkpoint, ValidFileParses) {
  const std::string& b = valid_checkpoint();
  ASSERT_GT(b.size(), 100u);
  const impsph::CheckpointReader r(b, "valid");
  EXPECT_EQ(r.real_bytes(), 8u);
  EXPECT_EQ(r.dim(), 2u);
  EXPECT_TRUE(r.has("config"));
  EXPECT_EQ(r.array<double>("field.x0", 64).size(), 64u);
}

template <class F>
void expect_checkpoint_error(const std::string& bytes, F&& describe, const char* expected_words) {
  try {
    impsph::CheckpointReader r(bytes, "fuzz");
    ADD_FAILURE() << describe() << ": accepted";
  } catch (const impsph::CheckpointError& e) {
    if (expected_words) {
      EXPECT_NE(std::string(e.what()).find(expected_words), std::string::npos) << e.what();
    }
  }
}

TEST(Checkpoint, TruncatedCorruptOrForeignFilesAreRejected) {
  const std::string& good = valid_checkpoint();
  expect_checkpoint_error("", [] { return "empty"; }, "too short");
  expect_checkpoint_error(std::string(64, 'x'), [] { return "garbage"; }, "not an impsph checkpoint");
  std::string v = good;
  v[8] = 99;  // version 99
  expect_checkpoint_error(v, [] { return "version"; }, "version 99 is not supported");
  expect_checkpoint_error(good.substr(0, 32), [] { return "header only"; }, "too short");
  for (std::size_t cut : {std::size_t(40), good.size() / 2, good.size() - 1})
    expect_checkpoint_error(good.substr(0, cut), [&] { return "cut at " + std::to_string(cut); }, "truncated");
  // Any single flipped byte past the version field is caught (by a size check or the checksum).
  std::mt19937 gen(1);
  std::uniform_int_distribution<std::size_t> where(12, good.size() - 1);
  std::uniform_int_distribution<int> bit(0, 7);
  for (int k = 0; k < 2000; ++k) {
    std::string b = good;
    const std::size_t at = where(gen);
    b[at] = char(b[at] ^ (1 << bit(gen)));
    expect_checkpoint_error(b, [&] { return "flip at " + std::to_string(at); }, nullptr);
  }
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

// Hostile content behind a valid checksum (as a bug or a hand-made file would give): mutations
// of the payload with the checksum recomputed. Parsing and restoring must end in a clean
// std::invalid_argument, or in a run that ends normally (0) or as diverged (3), never a crash.
TEST(Checkpoint, HostileContentWithValidChecksumIsHandled) {
  const std::string& good = valid_checkpoint();
  const fs::path dir = scratch("hostile");
  fs::create_directories(dir);
  std::mt19937 gen(7);
  std::uniform_int_distribution<std::size_t> where(32, good.size() - 9);
  int clean_errors = 0, runs = 0;
  for (int k = 0; k < 60; ++k) {
    std::string b = good.substr(0, good.size() - 8);
    for (int flips = 0; flips < 1 + k % 3; ++flips) b[where(gen)] = char(gen());
    const std::uint64_t h = fnv1a(b);
    b.append(reinterpret_cast<const char*>(&h), 8);
    const fs::path f = dir / "mutant.impsph";
    std::ofstream(f, std::ios::binary) << b;
    std::string log;
    const int rc = impsph("run --restart " + f.string() + " --steps 3 --quiet --out " + (dir / "out").string(), &log);
    ASSERT_TRUE(rc == 0 || rc == 2 || rc == 3) << "exit " << rc << ": " << log;
    if (rc == 2) {
      ++clean_errors;
      EXPECT_NE(log.find("impsph: "), std::string::npos) << log;
    } else {
      ++runs;
    }
  }
  EXPECT_GT(clean_errors, 0);  // most mutations hit structure or the configuration text
  fs::remove_all(dir);
}

// Random and hostile command lines: the parser always returns (never throws, never crashes);
// whatever it accepts as a run either validates or is rejected with std::invalid_argument.
TEST(CommandLine, HostileArgumentsGiveCleanErrors) {
  const std::vector<std::string> options = {
      "--nx", "--dim", "--hdx", "--mach", "--cfl", "--t-end", "--steps", "--scheme", "--positions", "--solver",
      "--relax", "--alpha", "--mindec", "--inc", "--tol", "--tol-max", "--tol-power", "--max-iters",
      "--anderson-depth", "--anderson-damping", "--skin", "--cells-per-radius", "--rebuild", "--precision",
      "--threads", "--log-residuals", "--vtk-every", "--checkpoint-every", "--quiet", "--progress-interval",
      "--restart", "--out", "--frobnicate", "-x", "--", "--nx=", "--cfl=-", "normal-impact", "run", "info",
      "--eos", "--gamma", "--amplitude", "--mode", "acoustic-wave", "taylor-green"};
  const std::vector<std::string> values = {
      "0", "-1", "1", "2", "7", "20", "1e308", "-1e308", "nan", "inf", "-inf", "1e-320", "abc", "", " ", "0x10",
      "99999999999999999999", "3.5", "imp-geometric", "anderson", "float", "auto", "\xff\xfe", "%s%n", "-",
      std::string(5000, 'a'), "normal-impact", "/dev/null", "tait", "0.1", "1e-3", "acoustic-wave"};
  std::mt19937 gen(2024);
  std::ostringstream sink;
  int accepted = 0, rejected = 0;
  for (int k = 0; k < 3000; ++k) {
    std::vector<std::string> args = {"impsph"};
    if (gen() % 8) args.push_back("run");
    if (gen() % 2) args.push_back(std::vector<std::string>{"normal-impact", "acoustic-wave", "taylor-green"}[gen() % 3]);
    const int n = int(gen() % 6);
    for (int i = 0; i < n; ++i) {
      args.push_back(options[gen() % options.size()]);
      if (gen() % 4) args.push_back(values[gen() % values.size()]);
    }
    if (gen() % 2) {
      args.push_back("--out");
      args.push_back("/tmp/impsph-fuzz-out");
    }
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    impsph::Command cmd;
    ASSERT_NO_THROW(cmd = impsph::parse_command_line(int(argv.size()), argv.data(), sink, sink));
    if (cmd.kind == impsph::Command::Kind::run) {
      try {
        impsph::validate(cmd.config);
        ++accepted;
      } catch (const std::invalid_argument& e) {
        EXPECT_FALSE(std::string(e.what()).empty());
        ++rejected;
      }
    } else if (cmd.kind == impsph::Command::Kind::done) {
      EXPECT_TRUE(cmd.exit_code == 0 || cmd.exit_code == 2);
      rejected += cmd.exit_code == 2;
    }
  }
  EXPECT_GT(rejected, 1000);
  EXPECT_GT(accepted, 10);
}

}  // namespace
