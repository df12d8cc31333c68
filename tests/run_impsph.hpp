#pragma once
// Running the impsph binary from a test and reading what it wrote.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace impsph::test {

struct Result {
  int code;            // exit code, or -1000 - signal when killed by one
  std::string output;  // stdout and stderr
};

// env: assignments put before the command, e.g. "IMPSPH_SIMD=sse2 ".
inline Result run_impsph(const std::string& args, const std::string& env = "") {
  const std::string cmd = env + std::string(IMPSPH_EXE) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (p && std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = p ? pclose(p) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1000 - (WIFSIGNALED(status) ? WTERMSIG(status) : 0), out};
}

// A fresh, empty-to-be path under the temporary directory, unique to this process.
inline std::filesystem::path scratch(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("impsph_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace impsph::test

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>

#include <chrono>
#include <thread>
#include <vector>

extern char** environ;

namespace impsph::test {

// The binary started in the background with its stdout and stderr in log; for signal tests.
struct Process {
  pid_t pid = -1;
  std::filesystem::path log;
};

inline Process spawn_impsph(const std::vector<std::string>& args, const std::filesystem::path& log) {
  std::vector<std::string> all = {IMPSPH_EXE};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  Process p;
  p.log = log;
  if (posix_spawn(&p.pid, IMPSPH_EXE, &fa, nullptr, argv.data(), environ) != 0) p.pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return p;
}

// Waits up to timeout_s for the process; its exit code (-1000 - signal if killed by one), or
// -1 if it is still running then.
inline int wait_for(const Process& p, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    int status = 0;
    const pid_t r = waitpid(p.pid, &status, WNOHANG);
    if (r == p.pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1000 - (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

// Waits (up to timeout_s) until the file exists and contains text.
inline bool wait_until_contains(const std::filesystem::path& file, const std::string& text, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s) {
    if (slurp(file).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

}  // namespace impsph::test
