#pragma once
// The driver's own error types, in a leaf header every layer may include: a failure on one rank
// is raised on all by its kind (parallel/collective.hpp), without that layer including the ones
// that throw it. (NonFinitePosition is the kernels' own: impsph/cell_list.hpp.)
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

}  // namespace impsph
