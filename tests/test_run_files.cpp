// A run's life in its output directory, as a demanding user meets it: the status in
// summary.json on every exit path, signals, a second run on the same directory, an old run's
// files, a full disk, temporaries of a killed run, checkpoints kept, tables continued.
#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "io/output.hpp"
#include "run_impsph.hpp"

namespace {

namespace fs = std::filesystem;
using impsph::test::Process;
using impsph::test::Result;
using impsph::test::scratch;
using impsph::test::slurp;
using impsph::test::spawn_impsph;
using impsph::test::wait_for;
using impsph::test::wait_until_contains;

Result impsph(const std::string& args) { return impsph::test::run_impsph(args); }

nlohmann::json summary(const fs::path& dir) { return nlohmann::json::parse(slurp(dir / "summary.json")); }

std::size_t lines(const fs::path& p) {
  std::ifstream f(p);
  std::size_t n = 0;
  for (std::string line; std::getline(f, line);) ++n;
  return n;
}

std::vector<std::string> checkpoints(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".impsph") out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// The temporaries (NAME.tmpPID) left in dir and dir/vtk.
std::vector<std::string> temporaries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const fs::path& d : {dir, dir / "vtk"}) {
    if (!fs::is_directory(d)) continue;
    for (const auto& e : fs::directory_iterator(d)) {
      const std::string n = e.path().filename().string();
      const auto at = n.rfind(".tmp");
      if (at != std::string::npos && at + 4 < n.size() && n.find_first_not_of("0123456789", at + 4) == std::string::npos)
        out.push_back(n);
    }
  }
  return out;
}

// Every table in dir holds whole rows: each line ends with a newline and has the header's
// number of fields.
void expect_whole_rows(const fs::path& dir) {
  for (const char* name : {"energy.csv", "solver.csv", "residuals.csv", "error.csv"}) {
    if (!fs::exists(dir / name)) continue;
    const std::string t = slurp(dir / name);
    if (t.empty()) continue;  // nothing written is no half row
    EXPECT_EQ(t.back(), '\n') << name << " ends in mid-row";
    std::istringstream in(t);
    std::string header;
    std::getline(in, header);
    const auto fields = std::count(header.begin(), header.end(), ',');
    std::size_t row = 0;
    for (std::string line; std::getline(in, line); ++row)
      ASSERT_EQ(std::count(line.begin(), line.end(), ','), fields) << name << " row " << row << ": " << line;
  }
}

// A small file system of its own, to fill for real: a tmpfs of kib KiB mounted at a scratch
// directory (as root); mounted() is false where that is not allowed.
class SmallDisk {
 public:
  SmallDisk(const std::string& name, std::size_t kib) : dir_(scratch(name)) {
    fs::create_directories(dir_);
    const std::string size = "size=" + std::to_string(kib) + "k";
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, size.c_str()) == 0;
    if (!mounted_) why_ = std::strerror(errno);
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
    fs::remove_all(dir_);
  }
  SmallDisk(const SmallDisk&) = delete;
  SmallDisk& operator=(const SmallDisk&) = delete;
  bool mounted() const { return mounted_; }
  const std::string& why() const { return why_; }
  const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
  bool mounted_ = false;
  std::string why_;
};

#define SKIP_UNLESS_MOUNTED(disk) \
  if (!(disk).mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (" << (disk).why() << ")"

// A step that never converges (tolerance 1e-150, near the smallest a double residual resolves;
// up to 1e7 iterations): only a signal ends it.
std::vector<std::string> endless(const fs::path& out) {
  return {"run", "normal-impact", "--nx", "8", "--tol", "1e-150", "--max-iters", "10000000", "--dt-control", "fixed",
          "--quiet", "--out", out.string()};
}

// While it runs the status is "running"; a signal in the middle of a step's fixed-point loop
// acts within the iteration: the step is rolled back, everything is written, exit 130.
void interrupt_with(int sig, const char* name) {
  SCOPED_TRACE(name);
  const fs::path out = scratch(std::string("signal_") + name);
  const Process p = spawn_impsph(endless(out), out.string() + ".log");
  ASSERT_GT(p.pid, 0);
  ASSERT_TRUE(wait_until_contains(out / "summary.json", "\"running\"", 20)) << slurp(p.log);
  EXPECT_EQ(summary(out)["status"], "running");
  EXPECT_TRUE(summary(out)["exit_code"].is_null());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // well inside step 1's iterations
  const auto t0 = std::chrono::steady_clock::now();
  kill(p.pid, sig);
  const int code = wait_for(p, 10);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (code == -1) kill(p.pid, SIGKILL), wait_for(p, 5);
  ASSERT_EQ(code, 130) << slurp(p.log);
  EXPECT_LT(took, 3.0);  // acts within the iteration (a few ms here), not at the step's end
  const auto j = summary(out);
  EXPECT_EQ(j["status"], "interrupted");
  EXPECT_EQ(j["exit_code"], 130);
  EXPECT_EQ(j["steps"], 0);  // step 1 was rolled back
  EXPECT_NE(j["message"].get<std::string>().find("rolled back to step 0"), std::string::npos) << j["message"];
  EXPECT_NE(j["message"].get<std::string>().find(std::string("interrupted by ") + name), std::string::npos)
      << j["message"];
  EXPECT_EQ(lines(out / "energy.csv"), 2u);  // header and step 0: nothing of the rolled-back step
  EXPECT_EQ(lines(out / "solver.csv"), 1u);
  EXPECT_EQ(temporaries(out), std::vector<std::string>{});
  EXPECT_FALSE(fs::exists(out / impsph::reserve_file_name));
  fs::remove_all(out);
  fs::remove(p.log);
}

// A run whose writes fail (env: e.g. the shell's ulimit, and whether SIGXFSZ is ignored): exit 1,
// `message` in its output and its final status "failed", its tables on whole rows, no
// temporaries or reserve left.
void expect_failed_write(const fs::path& out, const std::string& env, const std::string& message,
                                   const std::string& args = "normal-impact --nx 8 --cfl 0.5 --t-end 1000 --steps 2000") {
  fs::create_directories(out);
  const Result r = impsph::test::run_impsph("run " + args + " --progress-interval 0 --quiet --out " + out.string(), env);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
  const auto j = summary(out);
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["exit_code"], 1);
  EXPECT_NE(j["message"].get<std::string>().find(message), std::string::npos) << j["message"];
  ASSERT_FALSE(slurp(out / "energy.csv").empty());
  expect_whole_rows(out);
  EXPECT_EQ(temporaries(out), std::vector<std::string>{});
  EXPECT_FALSE(fs::exists(out / impsph::reserve_file_name));
  fs::remove_all(out);
}

TEST(Signals, InterruptActsWithinTheFixedPointLoop) {
  interrupt_with(SIGINT, "SIGINT");
  interrupt_with(SIGTERM, "SIGTERM");
  interrupt_with(SIGHUP, "SIGHUP");
  interrupt_with(SIGPIPE, "SIGPIPE");
}

// SIGQUIT (Ctrl-\) and a batch system's SIGXCPU and SIGXFSZ are handled like SIGTERM: by default
// they kill the run and leave its status "running".
TEST(Signals, QuitAndLimitSignalsInterruptLikeSigterm) {
  interrupt_with(SIGQUIT, "SIGQUIT");
  interrupt_with(SIGXCPU, "SIGXCPU");
  interrupt_with(SIGXFSZ, "SIGXFSZ");
}

// The limits themselves. Past the soft CPU time limit (ulimit -S -t) the run is interrupted;
// past the file size limit (ulimit -f) the write fails and the run ends failed, its tables on a
// whole row. Neither leaves "running" behind.
TEST(Signals, ResourceLimitsEndTheRunWithItsStatus) {
  const fs::path cpu = scratch("xcpu");
  std::string args;
  for (const auto& a : endless(cpu)) args += " " + a;
  Result r = impsph::test::run_impsph(args, "ulimit -S -t 1; ");
  EXPECT_EQ(r.code, 130) << r.output;
  auto j = summary(cpu);
  EXPECT_EQ(j["status"], "interrupted");
  EXPECT_EQ(j["exit_code"], 130);
  EXPECT_NE(j["message"].get<std::string>().find("SIGXCPU"), std::string::npos) << j["message"];
  fs::remove_all(cpu);
  expect_failed_write(scratch("xfsz"), "ulimit -f 64; ", "File too large");
  // A checkpoint (a temporary renamed into place) larger than the limit: the write fails, the
  // temporary goes with it (the signal's default action would leave it, half-written).
  expect_failed_write(scratch("xfsz_ck"), "ulimit -f 64; ", "checkpoint_000002.impsph: cannot write (File too large)",
                                "normal-impact --nx 40 --steps 4 --checkpoint-every 2");
}

// An interrupted run with checkpoints saves its last completed step, and continuing from it
// gives the tables of the uninterrupted run.
TEST(Signals, InterruptedRunCanBeContinued) {
  const fs::path out = scratch("interrupt_continue"), full = scratch("interrupt_full");
  const std::vector<std::string> args = {"run", "normal-impact", "--nx", "8", "--cfl", "0.1", "--t-end", "1000",
                                         "--progress-interval", "0", "--checkpoint-every",
                                         "100000", "--quiet", "--out", out.string()};
  const Process p = spawn_impsph(args, out.string() + ".log");
  ASSERT_TRUE(wait_until_contains(out / "solver.csv", "\n5,", 20)) << slurp(p.log);
  kill(p.pid, SIGINT);
  ASSERT_EQ(wait_for(p, 10), 130) << slurp(p.log);
  const long steps = summary(out)["steps"];
  const auto cks = checkpoints(out);
  ASSERT_EQ(cks.size(), 1u);
  char name[64];
  std::snprintf(name, sizeof name, "checkpoint_%06ld.impsph", steps);
  EXPECT_EQ(cks[0], name);
  // Continue to steps + 3, and compare with a run that went there at once.
  Result r = impsph("run --restart " + (out / name).string() + " --steps " + std::to_string(steps + 3) + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  r = impsph("run normal-impact --nx 8 --cfl 0.1 --t-end 1000 --steps " +
             std::to_string(steps + 3) + " --quiet --out " + full.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(slurp(out / "energy.csv"), slurp(full / "energy.csv"));
  EXPECT_EQ(slurp(out / "solver.csv"), slurp(full / "solver.csv"));
  fs::remove_all(out);
  fs::remove_all(full);
  fs::remove(p.log);
}

// kill -9 leaves no chance to write: the summary still says "running" (with the pid), never ok.
TEST(Signals, KilledRunIsNotReportedOk) {
  const fs::path out = scratch("kill9");
  const Process p = spawn_impsph(endless(out), out.string() + ".log");
  ASSERT_TRUE(wait_until_contains(out / "summary.json", "\"running\"", 20)) << slurp(p.log);
  kill(p.pid, SIGKILL);
  EXPECT_EQ(wait_for(p, 10), -1000 - SIGKILL);
  const auto j = summary(out);
  EXPECT_EQ(j["status"], "running");
  EXPECT_EQ(j["pid"], long(p.pid));
  fs::remove_all(out);
  fs::remove(p.log);
}

// A second run on a directory in use fails at once (exit 2), naming the other process, and
// touches nothing of the first run's.
TEST(OutputDirectory, SecondRunOnTheSameDirectoryIsRefused) {
  const fs::path out = scratch("locked");
  const Process p = spawn_impsph(endless(out), out.string() + ".log");
  ASSERT_TRUE(wait_until_contains(out / "summary.json", "\"running\"", 20)) << slurp(p.log);
  const std::string before = slurp(out / "energy.csv");
  const auto t0 = std::chrono::steady_clock::now();
  const Result r = impsph("run normal-impact --nx 8 --steps 2 --quiet --overwrite --out " + out.string());
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("in use by another impsph run, pid " + std::to_string(p.pid)), std::string::npos) << r.output;
  EXPECT_EQ(slurp(out / "energy.csv"), before);
  EXPECT_EQ(summary(out)["status"], "running");
  kill(p.pid, SIGTERM);
  EXPECT_EQ(wait_for(p, 10), 130);
  fs::remove_all(out);
  fs::remove(p.log);
}

// A directory that holds another run's results is refused; --overwrite removes that run's files
// (and only those) first.
TEST(OutputDirectory, AnotherRunsResultsNeedOverwrite) {
  const fs::path out = scratch("reuse");
  Result r = impsph("run normal-impact --nx 8 --steps 4 --log-residuals --vtk-every 2 --checkpoint-every 2 --quiet --out " +
                    out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ofstream(out / "notes.txt") << "mine";
  const std::string energy_before = slurp(out / "energy.csv");
  r = impsph("run normal-impact --nx 8 --steps 3 --quiet --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("holds another run's results"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--overwrite"), std::string::npos) << r.output;
  EXPECT_EQ(slurp(out / "energy.csv"), energy_before);
  r = impsph("run normal-impact --nx 8 --steps 3 --quiet --overwrite --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(summary(out)["steps"], 3);
  EXPECT_FALSE(fs::exists(out / "residuals.csv"));
  EXPECT_FALSE(fs::exists(out / "particles.pvd"));
  EXPECT_FALSE(fs::exists(out / "vtk"));
  EXPECT_TRUE(checkpoints(out).empty());
  EXPECT_EQ(slurp(out / "notes.txt"), "mine");
  fs::remove_all(out);
}

// --overwrite removes every file another run wrote, also those the new run does not write: a
// scene with an exact solution leaves error.csv, which a later run of a scene without one must
// not keep beside its own tables. Every file a run with all its writers on leaves is one of its
// run files.
TEST(OutputDirectory, OverwriteRemovesEveryFileOfTheOtherRun) {
  const fs::path out = scratch("overwrite_all");
  Result r = impsph("run acoustic-wave --nx 16 --steps 2 --log-residuals --vtk-every 1 --checkpoint-every 1 --quiet "
                    "--out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_TRUE(fs::exists(out / "error.csv"));
  std::vector<fs::path> written;
  for (const auto& e : fs::recursive_directory_iterator(out))
    if (!e.is_directory() && e.path().filename() != impsph::lock_file_name) written.push_back(e.path());
  std::sort(written.begin(), written.end());
  EXPECT_EQ(written, impsph::run_files(out));
  r = impsph("run normal-impact --nx 8 --steps 2 --quiet --overwrite --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(out / "error.csv"));
  EXPECT_FALSE(fs::exists(out / "residuals.csv"));
  EXPECT_FALSE(fs::exists(out / "vtk"));
  EXPECT_TRUE(checkpoints(out).empty());
  // A directory that holds only a stale error.csv holds another run's results too.
  fs::remove_all(out);
  fs::create_directories(out);
  std::ofstream(out / "error.csv") << "step,t,t_c0,u_l2,rho_l2\n";
  r = impsph("run normal-impact --nx 8 --steps 2 --quiet --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("holds another run's results (error.csv)"), std::string::npos) << r.output;
  fs::remove_all(out);
}

// A restart into its own directory continues it: the later checkpoints and snapshots of the
// abandoned continuation go, the tables are cut back to the checkpoint and continue, and end
// equal to the uninterrupted run's.
TEST(OutputDirectory, RestartIntoItsOwnDirectoryContinues) {
  const fs::path out = scratch("own"), ref = scratch("own_ref");
  const std::string args = "normal-impact --nx 8 --steps 12 --log-residuals --vtk-every 3 --checkpoint-every 4 "
                           "--keep-checkpoints 0 --quiet";
  ASSERT_EQ(impsph("run " + args + " --out " + ref.string()).code, 0);
  ASSERT_EQ(impsph("run " + args + " --out " + out.string()).code, 0);
  // A run that went on (and wrote its files) past step 4 before being restarted from it.
  Result r = impsph("run --restart " + (out / "checkpoint_000004.impsph").string() + " --steps 9 --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(checkpoints(out), (std::vector<std::string>{"checkpoint_000004.impsph", "checkpoint_000008.impsph"}));
  EXPECT_FALSE(fs::exists(out / "vtk" / "particles_000012.vtp"));
  EXPECT_EQ(summary(out)["steps"], 9);
  r = impsph("run --restart " + (out / "checkpoint_000008.impsph").string() + " --steps 12 --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"energy.csv", "solver.csv", "residuals.csv", "particles.pvd"})
    EXPECT_EQ(slurp(out / f), slurp(ref / f)) << f;
  fs::remove_all(out);
  fs::remove_all(ref);
}

// A restart needs the checkpointed run's tables beside the checkpoint; without them, or with
// them changed, it is refused (exit 2) before anything is written.
TEST(OutputDirectory, RestartWithoutItsTablesIsRefused) {
  const fs::path out = scratch("lonely"), elsewhere = scratch("lonely_ck"), again = scratch("lonely_again");
  ASSERT_EQ(impsph("run normal-impact --nx 8 --steps 4 --checkpoint-every 2 --quiet --out " + out.string()).code, 0);
  fs::create_directories(elsewhere);
  fs::copy_file(out / "checkpoint_000002.impsph", elsewhere / "checkpoint_000002.impsph");
  Result r = impsph("run --restart " + (elsewhere / "checkpoint_000002.impsph").string() + " --quiet --out " +
                    again.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("energy.csv"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(again / "summary.json"));
  // A changed byte in the recorded part of the table.
  std::string e = slurp(out / "energy.csv");
  e[e.size() / 3] = e[e.size() / 3] == '1' ? '2' : '1';
  std::ofstream(out / "energy.csv", std::ios::binary) << e;
  const std::string summary_before = slurp(out / "summary.json");
  r = impsph("run --restart " + (out / "checkpoint_000002.impsph").string() + " --quiet");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("does not begin with"), std::string::npos) << r.output;
  EXPECT_EQ(slurp(out / "summary.json"), summary_before);
  fs::remove_all(out);
  fs::remove_all(elsewhere);
  fs::remove_all(again);
}

// A restart whose --steps or --t-end ends at or before the checkpoint would run nothing: exit 2,
// and the directory is left as it was.
TEST(OutputDirectory, RestartThatRunsNothingIsRefused) {
  const fs::path out = scratch("nothing");
  ASSERT_EQ(impsph("run normal-impact --nx 8 --steps 4 --checkpoint-every 2 --quiet --out " + out.string()).code, 0);
  const std::string before = slurp(out / "summary.json");
  for (const char* args : {"--steps 1", "--steps 2", "--t-end 0.1", "--t-end 0.5"}) {
    const Result r = impsph("run --restart " + (out / "checkpoint_000004.impsph").string() + " --quiet " + args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find("nothing to run: the run is at step 4"), std::string::npos) << args << ": " << r.output;
  }
  EXPECT_EQ(slurp(out / "summary.json"), before);
  fs::remove_all(out);
}

// --restart without --out continues beside the checkpoint, not in the current directory (nor
// in a path read back from the checkpoint's JSON).
TEST(OutputDirectory, RestartWithoutOutWritesBesideTheCheckpoint) {
  const fs::path base = scratch("beside"), cwd = scratch("beside_cwd");
  fs::create_directories(base);
  fs::create_directories(cwd);
  Result r = impsph::test::run_impsph("run normal-impact --nx 8 --steps 4 --checkpoint-every 2 --quiet --out run1", "cd " + base.string() + " && ");
  ASSERT_EQ(r.code, 0) << r.output;
  r = impsph::test::run_impsph("run --restart " + (base / "run1" / "checkpoint_000002.impsph").string() + " --steps 6 --quiet",
                               "cd " + cwd.string() + " && ");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::is_empty(cwd));
  EXPECT_EQ(summary(base / "run1")["steps"], 6);
  fs::remove_all(base);
  fs::remove_all(cwd);
}

// An --out that is not UTF-8 is a valid path: the run works, summary.json is valid JSON, and a
// restart without --out continues in that very directory.
TEST(OutputDirectory, NonUtf8Path) {
  const fs::path base = scratch("utf8");
  const fs::path out = base / "run\xff\xfe";
  Result r = impsph("run normal-impact --nx 8 --steps 4 --checkpoint-every 2 --quiet --out '" + out.string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(summary(out)["status"], "ok");
  r = impsph("run --restart '" + (out / "checkpoint_000002.impsph").string() + "' --steps 6 --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(summary(out)["steps"], 6);
  std::size_t dirs = 0;
  for (const auto& e : fs::directory_iterator(base)) dirs += e.is_directory();
  EXPECT_EQ(dirs, 1u);
  fs::remove_all(base);
}

// Links (and other files that are not regular ones of their own) in the output directory are
// refused, exit 2, and nothing outside --out is written through them: not the lock, not a
// table, not vtk/.
TEST(OutputDirectory, LinksInTheOutputDirectoryAreRefused) {
  const fs::path base = scratch("links"), out = base / "out", victim = base / "victim.txt";
  const std::string run = "run normal-impact --nx 8 --steps 2 --vtk-every 1 --quiet --overwrite --out " + out.string();
  const auto reset = [&] {
    fs::remove_all(base);
    fs::create_directories(out);
    std::ofstream(victim) << "precious\n";
  };
  const auto expect_refused = [&](const std::string& what, const fs::path& named) {
    SCOPED_TRACE(what);
    const auto t0 = std::chrono::steady_clock::now();
    const Result r = impsph(run);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);  // no block
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(named.string() + " " + what), std::string::npos) << r.output;
    EXPECT_EQ(slurp(victim), "precious\n");
    EXPECT_FALSE(fs::is_regular_file(fs::symlink_status(out / "summary.json")));  // no run began
  };
  reset();
  fs::create_symlink(victim, out / ".impsph.lock");
  expect_refused("is a symbolic link", out / ".impsph.lock");
  // A dangling link: following it would create the file outside --out.
  reset();
  fs::create_symlink(base / "created.txt", out / ".impsph.lock");
  expect_refused("is a symbolic link", out / ".impsph.lock");
  EXPECT_FALSE(fs::exists(base / "created.txt"));
  reset();
  fs::create_hard_link(victim, out / ".impsph.lock");
  expect_refused("has 2 hard links", out / ".impsph.lock");
  reset();
  ASSERT_EQ(::mkfifo((out / ".impsph.lock").c_str(), 0644), 0);
  expect_refused("is not a regular file", out / ".impsph.lock");
  // A run's files, even with --overwrite (which would otherwise remove them), and the reserve.
  for (const char* name : {"energy.csv", "summary.json", "checkpoint_000001.impsph", impsph::reserve_file_name}) {
    reset();
    fs::create_symlink(victim, out / name);
    expect_refused("is a symbolic link", out / name);
  }
  // vtk/ elsewhere: the snapshots would be written (and old ones removed) there.
  reset();
  fs::create_directories(base / "elsewhere");
  std::ofstream(base / "elsewhere" / "particles_000001.vtp") << "theirs";
  fs::create_directory_symlink(base / "elsewhere", out / "vtk");
  expect_refused("is a symbolic link", out / "vtk");
  EXPECT_EQ(slurp(base / "elsewhere" / "particles_000001.vtp"), "theirs");
  EXPECT_EQ(std::distance(fs::directory_iterator(base / "elsewhere"), fs::directory_iterator()), 1);
  // And a run in the cleaned directory works.
  reset();
  const Result r = impsph(run);
  EXPECT_EQ(r.code, 0) << r.output;
  fs::remove_all(base);
}

// The writers themselves open without following links: a link put in place of a table, or of an
// atomically written file, is refused (std::invalid_argument) and its target left alone.
TEST(OutputDirectory, WritersDoNotFollowLinks) {
  const fs::path d = scratch("writer_links"), victim = d / "victim.txt";
  fs::create_directories(d);
  std::ofstream(victim) << "precious";
  fs::create_symlink(victim, d / "table.csv");
  impsph::AppendedFile t("head\n");
  EXPECT_THROW(t.create(d / "table.csv"), std::invalid_argument);
  impsph::AppendedFile u("head\n");
  u.create(d / "real.csv");
  fs::remove(d / "real.csv");
  fs::create_symlink(victim, d / "real.csv");  // replaced between two flushes
  u.add("row\n");
  EXPECT_THROW(u.flush(false), std::invalid_argument);
  EXPECT_THROW(impsph::write_file_atomic(d / "table.csv", "x"), std::invalid_argument);
  EXPECT_EQ(slurp(victim), "precious");
  EXPECT_TRUE(fs::is_symlink(d / "table.csv"));
  fs::remove_all(d);
}

// Temporaries a killed run left behind (NAME.tmpPID) are removed when the directory is next
// used.
TEST(OutputDirectory, StaleTemporariesAreRemoved) {
  const fs::path out = scratch("stale");
  fs::create_directories(out / "vtk");
  std::ofstream(out / "summary.json.tmp4242") << "{";
  std::ofstream(out / "checkpoint_000010.impsph.tmp17") << "x";
  std::ofstream(out / "vtk" / "particles_000002.vtp.tmp99") << "x";
  std::ofstream(out / "keep.tmpfile") << "mine";
  const Result r = impsph("run normal-impact --nx 8 --steps 2 --vtk-every 1 --quiet --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(out / "summary.json.tmp4242"));
  EXPECT_FALSE(fs::exists(out / "checkpoint_000010.impsph.tmp17"));
  EXPECT_FALSE(fs::exists(out / "vtk" / "particles_000002.vtp.tmp99"));
  EXPECT_TRUE(fs::exists(out / "keep.tmpfile"));
  fs::remove_all(out);
}

// A write that fails in mid-run (here: a file size limit, as a full disk would) ends the run
// with exit 1 and status failed, not ok; the tables hold whole rows only.
TEST(OutputDirectory, FailedWriteIsReportedFailed) {
  expect_failed_write(scratch("full"), "ulimit -f 64; trap '' XFSZ; ", "cannot write");
}

// A full disk (a small tmpfs the run fills with its tables) ends the run "failed" with the
// reason, even though summary.json itself can no longer be written as a new file: the final
// summary goes into the space reserved for it when the run began. The tables end on whole rows,
// and no temporary or reserve is left.
TEST(FullDisk, EndsFailedWithTheReason) {
  const SmallDisk disk("enospc", 256);
  SKIP_UNLESS_MOUNTED(disk);
  expect_failed_write(disk.dir() / "run", "", "No space left on device",
                      "normal-impact --nx 8 --cfl 0.5 --t-end 1e5 --steps 100000 --log-residuals --threads 1");
}

// A disk without room for the reserve: the run does not start (exit 1, saying why), and leaves
// no summary that could look like a live run.
TEST(FullDisk, NoRoomForTheReserveIsRefusedAtTheStart) {
  const SmallDisk disk("enospc_start", 8);
  SKIP_UNLESS_MOUNTED(disk);
  const fs::path out = disk.dir() / "run";
  const Result r = impsph("run normal-impact --nx 8 --steps 2 --threads 1 --quiet --out " + out.string());
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("cannot reserve 16 KiB for the final summary"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  EXPECT_FALSE(fs::exists(out / impsph::reserve_file_name));
  EXPECT_EQ(temporaries(out), std::vector<std::string>{});
}

// The reserve itself: on a disk filled to the last block, a file written anew fails, and
// replace() puts the content in the reserved blocks; content larger than the reserve is
// written anew once the reserve is released.
TEST(FullDisk, ReserveHoldsTheSpaceForItsFile) {
  const SmallDisk disk("reserve", 64);
  SKIP_UNLESS_MOUNTED(disk);
  const fs::path d = disk.dir(), target = d / "summary.json";
  const std::string content(3000, 'x');
  {
    impsph::SpaceReserve reserve(d, 16 * 1024);
    impsph::write_file_atomic(target, "{}");
    {
      std::ofstream fill(d / "filler", std::ios::binary);
      const std::string block(4096, 'f');
      while (fill.write(block.data(), std::streamsize(block.size())) && fill.flush()) {
      }
    }
    EXPECT_THROW(impsph::write_file_atomic(target, content), std::runtime_error);
    reserve.replace(target, content);
    EXPECT_EQ(slurp(target), content);
    EXPECT_FALSE(fs::exists(d / impsph::reserve_file_name));
  }
  EXPECT_EQ(slurp(target), content);  // the destructor leaves a used reserve's file alone
  fs::remove(d / "filler");
  {
    impsph::SpaceReserve small(d, 1024);
    small.replace(target, content);
    EXPECT_EQ(slurp(target), content);
    EXPECT_FALSE(fs::exists(d / impsph::reserve_file_name));
  }
  {
    const impsph::SpaceReserve unused(d, 1024);
    EXPECT_TRUE(fs::exists(d / impsph::reserve_file_name));
  }
  EXPECT_FALSE(fs::exists(d / impsph::reserve_file_name));
  EXPECT_EQ(temporaries(d), std::vector<std::string>{});
}

// The per-step output does not grow with the run: a checkpoint does not embed the tables (the
// same size at step 20 as at step 60), and only the newest --keep-checkpoints are kept.
TEST(OutputCost, CheckpointsDoNotGrowAndOnlyTheNewestAreKept) {
  const fs::path all = scratch("keep_all"), some = scratch("keep_some");
  Result r = impsph("run normal-impact --nx 8 --t-end 100 --steps 60 --log-residuals --vtk-every 1 --checkpoint-every 20 "
                    "--keep-checkpoints 0 --quiet --out " + all.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(checkpoints(all).size(), 3u);
  EXPECT_EQ(fs::file_size(all / "checkpoint_000020.impsph"), fs::file_size(all / "checkpoint_000060.impsph"));
  r = impsph("run normal-impact --nx 8 --steps 10 --checkpoint-every 1 --quiet --out " + some.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(checkpoints(some), (std::vector<std::string>{"checkpoint_000008.impsph", "checkpoint_000009.impsph",
                                                         "checkpoint_000010.impsph"}));
  fs::remove_all(all);
  fs::remove_all(some);
}

// Flushing every step (--progress-interval 0) writes the same tables as flushing at the end.
TEST(OutputCost, FlushingEveryStepWritesTheSameTables) {
  const fs::path a = scratch("flush_each"), b = scratch("flush_end");
  const std::string args = "run normal-impact --nx 8 --t-end 100 --steps 30 --log-residuals --vtk-every 7 --quiet";
  ASSERT_EQ(impsph(args + " --progress-interval 0 --out " + a.string()).code, 0);
  ASSERT_EQ(impsph(args + " --progress-interval 1e9 --out " + b.string()).code, 0);
  for (const char* f : {"energy.csv", "solver.csv", "residuals.csv", "particles.pvd"}) EXPECT_EQ(slurp(a / f), slurp(b / f)) << f;
  EXPECT_EQ(lines(a / "energy.csv"), 32u);
  fs::remove_all(a);
  fs::remove_all(b);
}

// The lists' reach (--lists) changes no result: the tables of an IMP with mid-point positions
// (iterates that move), of RK4 (stages that move) and of a 3D run are the same byte for byte.
TEST(OutputCost, TightListsWriteTheSameTables) {
  for (const std::string args : {"normal-impact --nx 16 --steps 8", "normal-impact --nx 16 --steps 8 --scheme rk4",
                                 "normal-impact --dim 3 --nx 8 --steps 4 --precision float"}) {
    const fs::path a = scratch("lists_tight"), b = scratch("lists_full");
    const Result ra = impsph("run " + args + " --quiet --out " + a.string());
    ASSERT_EQ(ra.code, 0) << args << "\n" << ra.output;
    const Result rb = impsph("run " + args + " --lists full --quiet --out " + b.string());
    ASSERT_EQ(rb.code, 0) << args << "\n" << rb.output;
    for (const char* f : {"energy.csv", "solver.csv"}) EXPECT_EQ(slurp(a / f), slurp(b / f)) << args << ": " << f;
    fs::remove_all(a);
    fs::remove_all(b);
  }
}

// An adaptive run whose step was cut cannot run past --max-steps silently: it stops there with
// status failed and says so.
TEST(Limits, AdaptiveRunStopsAtMaxSteps) {
  const fs::path out = scratch("adaptive_limit");
  // At CFL 4 relaxation with alpha 0 fails and the step is cut to CFL 1 (or below): the 4 steps
  // planned to t c0 = 1.6 become 16 or more.
  const Result r = impsph("run normal-impact --nx 20 --cfl 4 --t-end 1.6 --solver relax --max-iters 50 --dt-grow-after 100 "
                          "--max-steps 8 --quiet --out " + out.string());
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("--max-steps 8"), std::string::npos) << r.output;
  const auto j = summary(out);
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["steps"], 8);
  fs::remove_all(out);
}

// Unconverged steps a user asked for (a fixed iteration count) are reported on stderr and in
// summary.json, with --quiet too.
TEST(Warnings, UnconvergedStepsAreAlwaysReported) {
  const fs::path out = scratch("unconverged");
  const Result r = impsph("run normal-impact --nx 8 --steps 3 --max-iters 2 --dt-control fixed --allow-unconverged "
                          "--energy-bound inf --quiet --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("warning: 3 of 3 steps ended with an unconverged fixed point"), std::string::npos) << r.output;
  const auto j = summary(out);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["unconverged_steps"], 3);
  EXPECT_EQ(j["first_unconverged_step"], 1);
  ASSERT_FALSE(j["warnings"].empty());
  fs::remove_all(out);
}

// A run is "ok" only if it did what was asked to the accuracy asked. Each of these ended "ok",
// exit 0, before: now "suspect" (exit 4), with complete files and a message that says why.
struct SuspectRun {
  const char* args;
  const char* why;
};
void PrintTo(const SuspectRun& s, std::ostream* os) { *os << s.args; }
class Suspect : public ::testing::TestWithParam<SuspectRun> {};

TEST_P(Suspect, RunEndsSuspectWithItsFilesComplete) {
  const fs::path out = scratch("suspect");
  const Result r = impsph(std::string("run ") + GetParam().args + " --quiet --out " + out.string());
  EXPECT_EQ(r.code, 4) << r.output;
  EXPECT_NE(r.output.find("the result is suspect"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(GetParam().why), std::string::npos) << r.output;
  const auto j = summary(out);
  EXPECT_EQ(j["status"], "suspect");
  EXPECT_EQ(j["exit_code"], 4);
  EXPECT_NE(j["message"].get<std::string>().find("What may help"), std::string::npos);
  const long steps = j["steps"].get<long>();
  EXPECT_EQ(lines(out / "energy.csv"), std::size_t(steps) + 2);  // header, step 0, every step
  EXPECT_EQ(lines(out / "solver.csv"), std::size_t(steps) + 1);
  fs::remove_all(out);
}

INSTANTIATE_TEST_SUITE_P(
    Status, Suspect,
    ::testing::Values(
        // The cases, smaller: 15 of 15 relaxed steps unconverged, +4875 % of E0 at nx 40.
        SuspectRun{"normal-impact --scheme imp-arithmetic --positions start --solver relax --relax auto --alpha 0 "
                   "--mindec 0.3333333 --inc 0.2 --max-iters 15 --precision float --nx 20 --hdx 4 --mach 0.01 --cfl 2 "
                   "--dt-control fixed --steps 6",
                   "unconverged"},
        SuspectRun{"normal-impact --nx 12 --solver newton --cfl 20 --dt-control fixed --steps 3 --max-iters 5",
                   "unconverged"},
        SuspectRun{"normal-impact --nx 20 --scheme rk4 --cfl 2", "more than --energy-bound 0.1"},
        SuspectRun{"normal-impact --nx 20 --mach 1e-10 --steps 20", "more than --energy-bound 0.1"},
        // A fixed iteration count allowed, the energy still bounded.
        SuspectRun{"normal-impact --nx 12 --steps 3 --max-iters 2 --dt-control fixed --allow-unconverged",
                   "--energy-bound"}),
    [](const auto& info) { return "case" + std::to_string(info.index); });

// --energy-bound sets what "ok" allows: RK4 beyond its limit is ok with the bound off, and warned
// about; its drift (-20 %) within a bound of 0.5 is ok too.
TEST(Status, EnergyBoundIsTheUsersChoice) {
  for (const char* bound : {"inf", "0.5"}) {
    const fs::path out = scratch("bound");
    const Result r = impsph(std::string("run normal-impact --nx 20 --scheme rk4 --cfl 2 --energy-bound ") + bound +
                            " --quiet --out " + out.string());
    EXPECT_EQ(r.code, 0) << bound << r.output;
    EXPECT_NE(r.output.find("warning: the state energy changed by"), std::string::npos) << r.output;
    EXPECT_EQ(summary(out)["status"], "ok");
    fs::remove_all(out);
  }
}

// More threads than cores: a warning (in summary.json too); far more: refused.
TEST(Limits, ThreadsAboveTheCoresWarn) {
  const fs::path out = scratch("threads");
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const Result r = impsph("run normal-impact --nx 8 --steps 1 --quiet --threads " + std::to_string(cores + 1) +
                          " --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("warning: --threads"), std::string::npos) << r.output;
  EXPECT_NE(summary(out)["warnings"].dump().find("--threads"), std::string::npos);
  fs::remove_all(out);
}

// A failed allocation names what needed the memory and how much.
TEST(Limits, OutOfMemoryNamesTheAllocation) {
#if defined(__SANITIZE_ADDRESS__)
  const std::string env = "ASAN_OPTIONS=allocator_may_return_null=1:max_allocation_size_mb=256 ";
#else
  const std::string env = "ulimit -v 400000; ";
#endif
  const fs::path out = scratch("oom");
  // 3D nx 400: 6.4e7 particles, 512 MB per field of doubles.
  const Result r = impsph::test::run_impsph("run normal-impact --dim 3 --nx 400 --steps 1 --quiet --out " + out.string(), env);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("out of memory for the particle"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("MiB"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  fs::remove_all(out);
}

}  // namespace
