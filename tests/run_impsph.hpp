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
