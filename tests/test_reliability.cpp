// Reliability: restarts that continue bit for bit, runs that do not depend on the thread count,
// and parsers (command line, checkpoints) that answer hostile input with a clean error.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <limits>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/stat.h>
#include <zlib.h>

#include "app/assembly.hpp"
#include "app/cli.hpp"
#include "io/checkpoint.hpp"
#include "model/eos.hpp"
#include "io/output.hpp"
#include "particles/neighbourhood.hpp"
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
  // Residuals are the IMP's iterations: an explicit scheme refuses --log-residuals.
  std::stringstream words(GetParam().args);
  std::string scheme = impsph::IntegratorSettings{}.scheme;
  for (std::string w; words >> w;)
    if (w == "--scheme") words >> scheme;
  const bool implicit = impsph::is_implicit(scheme);
  const std::string common = std::string("--steps 24 --quiet ") + (implicit ? "--log-residuals " : "") + GetParam().args;
  ASSERT_EQ(impsph("run " + common + " --checkpoint-every 8 --out " + full.string()), 0);
  ASSERT_TRUE(fs::exists(full / "checkpoint_000008.impsph"));
  std::string log;
  ASSERT_EQ(impsph("run --restart " + (full / "checkpoint_000008.impsph").string() + " --out " + again.string(), &log),
            0)
      << log;
  for (const char* f : {"energy.csv", "solver.csv", "residuals.csv", "error.csv"}) {
    if (std::string(f) == "error.csv" && !fs::exists(full / f)) continue;  // a scene without an exact solution
    if (std::string(f) == "residuals.csv" && !implicit) continue;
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
                   "normal-impact --nx 20 --scheme imp-geometric --solver relax --relax auto --alpha 0.5 --mindec 1.5 --cfl 2"},
        SchemeCase{"symplectic", "normal-impact --nx 20 --scheme symplectic --cfl 0.2"},
        SchemeCase{"heun", "normal-impact --nx 20 --scheme heun --cfl 0.2"},
        SchemeCase{"rk4", "normal-impact --nx 20 --scheme rk4 --cfl 0.2"},
        SchemeCase{"float_3d", "normal-impact --dim 3 --nx 8 --precision float --cfl 1 --tol 1e-6"},
        SchemeCase{"tait", "normal-impact --nx 20 --eos tait --gamma 5 --cfl 1 --tol 1e-10"},
        SchemeCase{"acoustic_wave", "acoustic-wave --nx 17 --amplitude 0.01 --mode 2 --solver anderson --cfl 4 --tol 1e-10 --t-end 20"},
        SchemeCase{"acoustic_wave_3d_float", "acoustic-wave --dim 3 --nx 10 --precision float --cfl 1 --tol 1e-6"},
        SchemeCase{"taylor_green", "taylor-green --nx 20 --cfl 1 --tol 1e-10 --eos tait"},
        SchemeCase{"taylor_green_rk4", "taylor-green --nx 20 --scheme rk4 --cfl 0.5"},
        // Rejected attempts and a step that grows back across the checkpoint.
        SchemeCase{"adaptive", "normal-impact --nx 20 --cfl 3 --max-iters 40 --dt-grow-after 3"},
        // Goal cheapest: the probe of a smaller step at step 9 is judged against the cost of the
        // requested step measured at step 8, before the checkpoint.
        SchemeCase{"cheapest",
                   "normal-impact --nx 20 --cfl 2 --dt-goal cheapest --dt-grow-after 8 --solver anderson --tol 1e-10 --t-end 100"}),
    [](const ::testing::TestParamInfo<SchemeCase>& info) { return std::string(info.param.name); });

// The same run on 1 and 2 threads writes the same energy.csv (and error.csv), byte for byte.
TEST(Determinism, EnergyTableDoesNotDependOnThreads) {
  for (const char* args : {"normal-impact --scheme imp-geometric --cfl 2 --solver relax --alpha 0.5 --tol 1e-10",
                           "normal-impact --scheme imp-geometric --solver anderson --cfl 5 --tol 1e-8",
                           "normal-impact --scheme rk4 --cfl 0.2", "acoustic-wave --solver anderson --cfl 3 --tol 1e-10",
                           "taylor-green --cfl 2 --solver relax --alpha 0.5 --tol 1e-10",
                           "normal-impact --solver newton --cfl 2 --tol 1e-8"}) {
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

// A short run with a checkpoint at step 2, kept for the tests (a restart continues the tables
// beside the checkpoint); the checkpoint's bytes to corrupt.
const fs::path& checkpointed_run() {
  static const fs::path d = [] {
    const fs::path dir = scratch("ck");
    impsph("run normal-impact --nx 8 --steps 2 --checkpoint-every 2 --quiet --out " + dir.string());
    return dir;
  }();
  return d;
}

const std::string& valid_checkpoint() {
  static const std::string bytes = slurp(checkpointed_run() / "checkpoint_000002.impsph");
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

// A version-5 checkpoint's checksums recomputed (the header's, of its first 48 bytes and the
// head, and the trailer's, of everything before it), as a bug or a hand-made file would have them.
std::string resealed(std::string b) {
  std::uint64_t head = 0;
  std::memcpy(&head, b.data() + 40, 8);
  head = std::min<std::uint64_t>(head, b.size() - 68);
  const auto* p = reinterpret_cast<const Bytef*>(b.data());
  const std::uint32_t h = std::uint32_t(crc32_z(crc32_z(0, p, 48), p + 64, std::size_t(head)));
  std::memcpy(b.data() + 48, &h, 4);
  const std::uint32_t all = std::uint32_t(crc32_z(0, p, b.size() - 4));
  std::memcpy(b.data() + b.size() - 4, &all, 4);
  return b;
}

// Hostile content behind valid checksums (as a bug or a hand-made file would give): mutations
// of the header, head and particles with the checksums recomputed. Parsing and restoring must
// end in a clean std::invalid_argument, or in a run that ends normally (0) or as diverged (3),
// never a crash.
TEST(Checkpoint, HostileContentWithValidChecksumIsHandled) {
  const std::string& good = valid_checkpoint();
  ASSERT_EQ(resealed(good), good);
  const fs::path dir = checkpointed_run();  // the mutant sits beside the run's tables
  std::mt19937 gen(7);
  std::uniform_int_distribution<std::size_t> where(12, good.size() - 5);
  int clean_errors = 0, runs = 0;
  for (int k = 0; k < 60; ++k) {
    std::string b = good;
    for (int flips = 0; flips < 1 + k % 3; ++flips) b[where(gen)] = char(gen());
    const fs::path f = dir / "mutant.impsph";
    std::ofstream(f, std::ios::binary) << resealed(b);
    std::string log;
    const int rc = impsph("run --restart " + f.string() + " --steps 3 --quiet --overwrite --out " + (dir / "out").string(), &log);
    // A state mutated past its checks may run to the end with its energy off: "suspect", exit 4.
    ASSERT_TRUE(rc == 0 || rc == 2 || rc == 3 || rc == 4) << "exit " << rc << ": " << log;
    if (rc == 2) {
      ++clean_errors;
      EXPECT_NE(log.find("impsph: "), std::string::npos) << log;
    } else {
      ++runs;
    }
  }
  EXPECT_GT(clean_errors, 0);  // most mutations hit structure or the configuration text
  EXPECT_GT(runs, 0);          // and some are restored and run
}

// A checkpoint of format version 4, written by impsph d156d01 (tests/fixtures/
// make_checkpoint_v4.sh), restarts in this version and continues the uninterrupted run's tables
// byte for byte. Its configuration holds the options of that version only: an option added since
// that is not marked later_addition() (options/options.hpp) is missing from it, and this test
// fails ("run configuration: '...' is missing"), as every older checkpoint would.
TEST(FixtureCheckpoint, Version4RestartsBitForBit) {
  const fs::path fixture = fs::path(IMPSPH_FIXTURE_DIR) / "checkpoint_v4";
  const fs::path src = scratch("fixture_v4"), out = scratch("fixture_v4_out");
  fs::copy(fixture, src);  // a restart reads the tables beside the checkpoint: not in the source tree
  std::string log;
  ASSERT_EQ(impsph("run --restart " + (src / "checkpoint_000003.impsph").string() + " --quiet --out " + out.string(), &log), 0)
      << log;
  for (const char* table : {"energy.csv", "solver.csv", "residuals.csv"})
    EXPECT_EQ(slurp(out / table), slurp(fixture / table)) << table;
  fs::remove_all(src);
  fs::remove_all(out);
}

// A version-5 checkpoint's header checksum recomputed (of its first 48 bytes and the head).
void reseal_header(std::string& b) {
  std::uint64_t head = 0;
  std::memcpy(&head, b.data() + 40, 8);
  const auto* p = reinterpret_cast<const Bytef*>(b.data());
  const std::uint32_t h = std::uint32_t(crc32_z(crc32_z(0, p, 48), p + 64, std::size_t(head)));
  std::memcpy(b.data() + 48, &h, 4);
}

// Bounded reads: sparse files of 3 GiB whose header announces just that payload are refused
// before the payload is read: at once, and with the restart's peak memory far below the file's
// size (before: read whole, 3.1 GB resident, 20-30 s, then "checksum mismatch"). Cases: the
// version-4 fixture's header patched (its blob headers do not reach the end), a version-5
// header announcing 4e7 particles (its directory disagrees), and one whose directory agrees too
// (the scene, of 64 particles, disagrees).
TEST(Checkpoint, HugeSparseFilesAreRefusedBeforeTheyAreRead) {
  const fs::path d = scratch("sparse");
  fs::create_directories(d);
  const std::uint64_t size = std::uint64_t(3) << 30;
  const auto sparse = [&](const std::string& name, const std::string& head, std::uint64_t bytes) {
    const fs::path f = d / name;
    std::ofstream(f, std::ios::binary) << head;
    fs::resize_file(f, bytes);
    return f;
  };
  std::vector<std::pair<fs::path, const char*>> cases;
  {
    std::string v4 = slurp(fs::path(IMPSPH_FIXTURE_DIR) / "checkpoint_v4" / "checkpoint_000003.impsph");
    const std::uint64_t payload = size - 40;
    std::memcpy(v4.data() + 24, &payload, 8);
    cases.push_back({sparse("v4.impsph", v4, size), "malformed blob"});
  }
  std::string v5 = valid_checkpoint();
  std::uint64_t head = 0, particles = 0;
  std::memcpy(&head, v5.data() + 40, 8);
  std::memcpy(&particles, v5.data() + 32, 8);
  const std::uint64_t bytes_each = (v5.size() - 68 - head) / particles;
  const std::uint64_t huge = (size - 68 - head) / bytes_each;
  v5.resize(std::size_t(64 + head));
  const std::uint64_t payload = head + huge * bytes_each;
  std::memcpy(v5.data() + 24, &payload, 8);
  std::memcpy(v5.data() + 32, &huge, 8);
  reseal_header(v5);
  cases.push_back({sparse("v5.impsph", v5, 68 + payload), "particles of"});
  // The directory's per-particle lengths made to agree with the header.
  std::uint32_t blobs = 0;
  std::memcpy(&blobs, v5.data() + 20, 4);
  for (std::size_t at = 64, k = 0; k < blobs; ++k) {
    std::uint32_t name_len = 0, each = 0;
    std::memcpy(&name_len, v5.data() + at, 4);
    std::memcpy(&each, v5.data() + at + 4 + name_len, 4);
    const std::uint64_t length = huge * each;
    if (each) std::memcpy(v5.data() + at + 8 + name_len, &length, 8);
    at += 16 + name_len;
  }
  reseal_header(v5);
  cases.push_back({sparse("v5_directory.impsph", v5, 68 + payload), "the scene has 64"});
  for (const auto& [file, words] : cases) {
    const auto t0 = std::chrono::steady_clock::now();
    const impsph::test::Result r =
        impsph::test::run_impsph("run --restart " + file.string() + " --quiet --out " + (d / "out").string(), "timeout 60 ");
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.code, 2) << file << ": " << r.output;
    EXPECT_NE(r.output.find(words), std::string::npos) << file << ": " << r.output;
    EXPECT_LT(s, 5.0) << file;
  }
  // The largest resident size of any process this test binary has waited for (the restarts
  // above and every smaller run of other tests): far below the 3 GiB a whole read takes.
  struct rusage ru {};
  ::getrusage(RUSAGE_CHILDREN, &ru);
  EXPECT_LT(double(ru.ru_maxrss) * 1024, 0.5 * double(size));
  fs::remove_all(d);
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
      "--max-steps", "--keep-checkpoints", "--overwrite", "--dt-control", "--dt-min", "--dt-grow-after", "--eos",
      "--gamma", "--amplitude", "--mode", "acoustic-wave", "taylor-green"};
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
        impsph::check_applicable(cmd.config, cmd.given);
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

// Every option, given alone, is either accepted or refused with a message that names it, in
// every combination of scheme, solver, relaxation, step control, scene, EOS and checkpointing;
// and each is accepted in at least one (no option that can never be given).
TEST(Options, EveryOptionSaysWhereItApplies) {
  std::vector<impsph::RunConfig> runs;
  for (const std::string scheme : {"imp-geometric", "rk4"})
    for (const std::string solver : {"relax", "anderson", "newton"})
      for (auto relax : {impsph::Relaxation::fixed, impsph::Relaxation::automatic, impsph::Relaxation::geometric})
        for (auto control : {impsph::DtControl::adaptive, impsph::DtControl::fixed})
          for (const std::string& scene : impsph::scene_names())
            for (const std::string& eos : impsph::eos_names(impsph::Equations{}))
              for (const long checkpoint_every : {0L, 10L}) {
                impsph::RunConfig c;
                c.integrator.scheme = scheme;
                c.solver.solver = impsph::is_implicit(scheme) ? solver : "relax";
                c.solver.relax = relax;
                c.time.dt_control = control;
                c.scene.name = scene;
                c.model.eos = eos;
                c.output.checkpoint_every = checkpoint_every;
                runs.push_back(c);
              }
  for (const auto& r : impsph::all_options()) {
    int accepted = 0;
    for (const auto& c : runs) {
      try {
        impsph::check_applicable(c, {r.flag()});
        ++accepted;
      } catch (const std::invalid_argument& e) {
        EXPECT_EQ(std::string(e.what()).rfind(r.flag() + " applies to ", 0), 0u) << e.what();
      }
    }
    EXPECT_GT(accepted, 0) << r.flag();
  }
}

// Only options the user gave are refused, and each is refused only where it does not apply.
TEST(Options, ApplicabilityOfGivenOptions) {
  impsph::RunConfig c;
  c.integrator.scheme = "heun";
  EXPECT_NO_THROW(impsph::check_applicable(c, {}));
  EXPECT_NO_THROW(impsph::check_applicable(c, {"--cfl", "--nx"}));
  for (const char* o : {"--alpha", "--positions", "--tol", "--anderson-depth", "--mindec", "--solver", "--log-residuals"})
    EXPECT_THROW(impsph::check_applicable(c, {o}), std::invalid_argument) << o;
  c.integrator.scheme = "imp-geometric";
  c.solver.solver = "relax";
  EXPECT_NO_THROW(impsph::check_applicable(c, {"--alpha", "--positions", "--tol", "--relax", "--log-residuals"}));
  EXPECT_THROW(impsph::check_applicable(c, {"--anderson-damping"}), std::invalid_argument);
  c.solver.solver = "anderson";
  EXPECT_NO_THROW(impsph::check_applicable(c, {"--anderson-damping", "--tol"}));
  EXPECT_THROW(impsph::check_applicable(c, {"--alpha"}), std::invalid_argument);
  c.time.dt_control = impsph::DtControl::fixed;
  EXPECT_THROW(impsph::check_applicable(c, {"--dt-min"}), std::invalid_argument);
  // --keep-checkpoints of a run that writes none would change nothing.
  EXPECT_THROW(impsph::check_applicable(c, {"--keep-checkpoints"}), std::invalid_argument);
  c.output.checkpoint_every = 10;
  EXPECT_NO_THROW(impsph::check_applicable(c, {"--keep-checkpoints"}));
}

// A solver's history (Keep::step_history) is not reordered by a step's first sort, where nothing
// reads it, and is reordered like every other field by a sort within the step.
TEST(Neighbourhood, StepHistoryFollowsOnlyTheSortsWithinAStep) {
  const int nx = 12;
  const std::size_t n = std::size_t(nx * nx);
  impsph::Particles<double, 2> P(n);
  const double dx = 1.0 / nx, h = 2 * dx;
  const impsph::FieldId carried = P.add("c", impsph::Keep::carried);
  const impsph::FieldId history = P.add("h", impsph::Keep::step_history);
  // Positions in reverse cell order, so that the sort permutes them.
  const auto place = [&] {
    auto x = P[P.x()];
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t k = n - 1 - i;
      x[0][i] = (double(k % std::size_t(nx)) + 0.5) * dx;
      x[1][i] = (double(k / std::size_t(nx)) + 0.5) * dx;
    }
  };
  const auto label = [&] {
    for (std::size_t i = 0; i < n; ++i) P[carried][i] = P[history][i] = double(i);
  };
  place();
  label();
  impsph::NeighbourSettings s;
  s.rebuild = impsph::Rebuild::always;
  impsph::Neighbourhood<double, 2> nb(2 * h, h, s);
  nb.start_step();
  ASSERT_TRUE(nb.prepare(P, P.x()));
  std::size_t moved = 0;
  for (std::size_t i = 0; i < n; ++i) {
    moved += P[carried][i] != double(i) ? 1 : 0;
    EXPECT_EQ(P[history][i], double(i)) << "the step's first sort reordered the history at " << i;
  }
  EXPECT_GT(moved, n / 2);  // the sort did permute
  place();
  label();
  ASSERT_TRUE(nb.prepare(P, P.x()));  // within the step
  moved = 0;
  for (std::size_t i = 0; i < n; ++i) {
    moved += P[carried][i] != double(i) ? 1 : 0;
    EXPECT_EQ(P[history][i], P[carried][i]) << "a sort within the step left the history behind at " << i;
  }
  EXPECT_GT(moved, n / 2);
}

// The lists' reach follows the motion between sorts (particles/neighbourhood.hpp, "Lists"): the
// whole skin at a run's first sort, four times the last interval's largest displacement at a
// step's first sort, widened to the whole skin (without a sort) when a particle outruns it;
// --lists full keeps the whole skin.
TEST(Neighbourhood, ListsReachAsFarAsTheLastIntervalsMotion) {
  const int nx = 30;
  const std::size_t n = std::size_t(nx * nx);
  const double dx = 1.0 / nx, h = 2 * dx, skin = 0.25 * h;
  for (const auto reach : {impsph::ListReach::tight, impsph::ListReach::full}) {
    impsph::Particles<double, 2> P(n);
    auto x = P[P.x()];
    for (std::size_t i = 0; i < n; ++i) {
      x[0][i] = (double(i % std::size_t(nx)) + 0.5) * dx;
      x[1][i] = (double(i / std::size_t(nx)) + 0.5) * dx;
    }
    const auto move = [&](double by) {
      x = P[P.x()];
      for (std::size_t i = 0; i < n; ++i) x[0][i] += by;
    };
    impsph::NeighbourSettings s;
    s.lists = reach;
    impsph::Neighbourhood<double, 2> nb(2 * h, h, s);
    const bool tight = reach == impsph::ListReach::tight;
    nb.start_step();
    ASSERT_TRUE(nb.prepare(P, P.x()));
    EXPECT_EQ(nb.list_skin(), skin);  // nothing seen yet
    move(0.01 * h);
    EXPECT_FALSE(nb.prepare(P, P.x()));
    nb.start_step();
    ASSERT_TRUE(nb.prepare(P, P.x()));
    EXPECT_NEAR(nb.list_skin(), tight ? 0.04 * h : skin, 1e-12);
    move(0.015 * h);  // within list_skin/2 = 0.02 h
    EXPECT_FALSE(nb.prepare(P, P.x()));
    EXPECT_EQ(nb.list_widenings(), 0);
    move(0.01 * h);  // 0.025 h from the sort: beyond it, within skin/2
    EXPECT_FALSE(nb.prepare(P, P.x()));
    EXPECT_EQ(nb.list_widenings(), tight ? 1 : 0);
    EXPECT_EQ(nb.list_skin(), skin);
    EXPECT_EQ(nb.sorts(), 2);
    nb.start_step();  // a quiet interval: the floor, skin/32
    ASSERT_TRUE(nb.prepare(P, P.x()));
    EXPECT_NEAR(nb.list_skin(), tight ? 0.1 * h : skin, 1e-12);
    nb.start_step();
    ASSERT_TRUE(nb.prepare(P, P.x()));
    EXPECT_NEAR(nb.list_skin(), tight ? skin / 32 : skin, 1e-12);
  }
}

// Particles that clump into one cell stop the sweep with std::domain_error (the run loop's
// divergence), naming the cell; a lattice compressed by a few per cent does not.
TEST(Neighbourhood, ClumpedParticlesAreStopped) {
  const int nx = 30;
  impsph::Particles<double, 2> P(std::size_t(nx * nx));
  const double dx = 1.0 / nx, h = 2 * dx;
  auto x = P[P.x()];
  for (int i = 0; i < nx * nx; ++i) {
    x[0][i] = (i % nx + 0.5) * dx;
    x[1][i] = (i / nx + 0.5) * dx;
  }
  impsph::NeighbourSettings s;
  s.rebuild = impsph::Rebuild::always;
  impsph::Neighbourhood<double, 2> nb(2 * h, h, s);
  ASSERT_TRUE(nb.prepare(P, P.x()));
  const std::size_t first = nb.first_largest_cell();
  EXPECT_GT(first, 0u);
  x = P[P.x()];
  for (int i = 0; i < nx * nx; ++i) x[0][i] *= 0.95, x[1][i] *= 0.95;
  EXPECT_NO_THROW(nb.prepare(P, P.x()));
  x = P[P.x()];
  for (int i = 0; i < nx * nx; ++i)
    if (i % 2) x[0][i] = x[1][i] = 0.5;  // half of them in one point
  try {
    nb.prepare(P, P.x());
    ADD_FAILURE() << "a clump of " << nx * nx / 2 << " particles was accepted";
  } catch (const std::domain_error& e) {
    EXPECT_NE(std::string(e.what()).find("particles clumped: neighbour cell ("), std::string::npos) << e.what();
    const std::string what = e.what();
    const auto at = what.find("holds ");
    ASSERT_NE(at, std::string::npos) << what;
    EXPECT_GE(std::stol(what.substr(at + 6)), nx * nx / 2) << what;  // the clump, and the lattice's few there
  }
}

TEST(Neighbourhood, IsolatedParticlesAreCounted) {
  std::vector<double> x0 = {0.0, 0.1, 0.25, 1.0, 3.0}, x1 = {0.0, 0.0, 0.0, 1.0, 3.05};
  impsph::CellListOptions<double, 2> o;
  o.radius = 0.2;
  std::size_t first = 99;
  const auto isolated = [&] { return impsph::count_isolated<double, 2>({x0.data(), x1.data()}, 5, o, &first); };
  EXPECT_EQ(isolated(), 2u);  // the ones at (1, 1) and (3, 3.05)
  EXPECT_EQ(first, 3u);
  o.radius = 0.01;
  EXPECT_EQ(isolated(), 5u);
  EXPECT_EQ(first, 0u);
}

// A position that becomes NaN in a run is met by the neighbour search (NonFinitePosition): the
// run loop reports it as a divergence (the command's exit 3) and restores the step's start.
TEST(RunLoop, NonFinitePositionIsADivergence) {
  for (const char* scheme : {"imp-geometric", "rk4"}) {
    impsph::RunConfig c;
    c.scene.nx = 8;
    c.integrator.scheme = scheme;
    c.time.dt_control = impsph::DtControl::fixed;
    c.output.out = "unused";
    impsph::Assembly<double, 2> run(c);
    run.particles[run.particles.x()[0]][5] = std::numeric_limits<double>::quiet_NaN();
    try {
      run.loop->step(run.dt);
      ADD_FAILURE() << scheme << ": a NaN position was accepted";
    } catch (const impsph::Diverged& e) {
      EXPECT_FALSE(std::string(e.what()).empty());
    }
    EXPECT_EQ(run.loop->clock.step, 0) << scheme;
  }
}

// The appended file: buffered rows, rollback of a step's rows, resume from a prefix (in the
// same file and into another), a footer that stays last.
TEST(AppendedFile, AppendRollbackResume) {
  const fs::path d = scratch("appended");
  fs::create_directories(d);
  impsph::AppendedFile f("head\n", "END\n");
  f.add("a\n");
  f.create(d / "t");
  EXPECT_EQ(slurp(d / "t"), "head\na\nEND\n");
  f.commit();
  f.add("b\n");
  const auto len = f.length();
  const auto sum = f.checksum();
  f.commit();
  f.add("partial\n");
  f.rollback();
  f.flush(true);
  EXPECT_EQ(slurp(d / "t"), "head\na\nb\nEND\n");
  f.add("c\n");
  f.flush(false);
  EXPECT_EQ(slurp(d / "t"), "head\na\nb\nc\nEND\n");
  impsph::AppendedFile g("head\n", "END\n");
  g.resume(d / "u", d / "t", len, sum);  // another file: the prefix is copied
  EXPECT_EQ(slurp(d / "u"), "head\na\nb\nEND\n");
  impsph::AppendedFile k("head\n", "END\n");
  k.resume(d / "t", d / "t", len, sum);  // the same file: cut back
  k.add("z\n");
  k.flush(false);
  EXPECT_EQ(slurp(d / "t"), "head\na\nb\nz\nEND\n");
  const std::string all = "head\na\nb\nz\n";
  EXPECT_EQ(k.checksum(), impsph::fnv1a(all.data(), all.size()));
  impsph::AppendedFile bad("head\n", "END\n");
  EXPECT_THROW(bad.resume(d / "v", d / "missing", len, sum), std::invalid_argument);
  EXPECT_THROW(bad.resume(d / "v", d / "t", len, sum + 1), std::invalid_argument);
  EXPECT_THROW(bad.resume(d / "v", d / "t", 1000, sum), std::invalid_argument);
  fs::remove_all(d);
}

// Hostile files given to --restart: devices, FIFOs, directories, empty files, headers that
// announce more than the file holds: each a clean exit 2, at once (no unbounded read, no block).
TEST(Checkpoint, HostileFilesGiveCleanErrors) {
  const fs::path d = scratch("hostile_files");
  fs::create_directories(d / "adir");
  ::mkfifo((d / "fifo").c_str(), 0644);
  std::ofstream(d / "empty");
  std::string big = valid_checkpoint();
  const std::uint64_t huge = 1ull << 40;
  std::memcpy(big.data() + 24, &huge, 8);
  std::ofstream(d / "huge_header.impsph", std::ios::binary) << big;
  const std::string v = valid_checkpoint();
  std::ofstream(d / "padded.impsph", std::ios::binary) << v << std::string(1000, '\0');
  const std::vector<std::pair<std::string, const char*>> cases = {
      {"/dev/zero", "not a regular file"},       {"/dev/null", "not a regular file"},
      {(d / "fifo").string(), "a FIFO"},         {(d / "adir").string(), "a directory"},
      {(d / "empty").string(), "too short"},     {(d / "huge_header.impsph").string(), "announces"},
      {(d / "padded.impsph").string(), "padded"}, {(d / "missing").string(), "cannot open"}};
  for (const auto& [file, words] : cases) {
    const auto t0 = std::chrono::steady_clock::now();
    const impsph::test::Result r =
        impsph::test::run_impsph("run --restart " + file + " --quiet --out " + (d / "out").string(), "timeout 20 ");
    EXPECT_EQ(r.code, 2) << file << ": " << r.output;
    EXPECT_NE(r.output.find(words), std::string::npos) << file << ": " << r.output;
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0) << file;
  }
  fs::remove_all(d);
}

}  // namespace
