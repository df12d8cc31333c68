#pragma once
// The driver's own error types, in a leaf header every layer may include: a failure on one rank
// is raised on all by its kind (parallel/collective.hpp), without that layer including the ones
// that throw it. (NonFinitePosition is the kernels' own: impsph/cell_list.hpp.)
#include <exception>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>

namespace impsph {

// A checkpoint that does not check out (magic, version, sizes, checksum, a missing or mis-sized
// blob): bad input, exit 2.
struct CheckpointError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// An allocation that failed, named: what needed the memory and how much (a std::bad_alloc).
class OutOfMemory : public std::bad_alloc {
 public:
  explicit OutOfMemory(std::string what) : what_(std::move(what)) {}
  const char* what() const noexcept override { return what_.c_str(); }

 private:
  std::string what_;
};

// What an exception says to the user: a plain std::bad_alloc (whose what() is "std::bad_alloc")
// as "out of memory"; an OutOfMemory names what needed the memory.
inline std::string failure_text(const std::exception& e) {
  const std::string what = e.what();
  return what == "std::bad_alloc" ? "out of memory" : what;
}

}  // namespace impsph
