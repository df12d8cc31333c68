#pragma once
// Errors on some ranks raised on all. A part of a run that can fail on one rank only (its
// particles, its files) runs inside collectively(): the failure of the lowest failing rank is
// raised on every rank, as an exception of the same kind with the same message, marked Agreed.
// The command's main() prints an agreed error once (rank 0) and exits with its status on every
// rank; any other exception on a distributed run ends the whole job (abort_all), so that no rank
// is left waiting in a collective. On one rank collectively() just runs its function.
#include <new>
#include <stdexcept>
#include <string>

#include "errors.hpp"
#include "impsph/cell_list.hpp"
#include "parallel/communicator.hpp"

namespace impsph {

struct Agreed {
  virtual ~Agreed() = default;
};
template <class E>
struct AgreedError final : E, Agreed {
  explicit AgreedError(const std::string& what) : E(what) {}
};
inline bool is_agreed(const std::exception& e) { return dynamic_cast<const Agreed*>(&e) != nullptr; }

namespace failure_kind {
enum : int { none = 0, invalid_argument, domain_error, non_finite_position, checkpoint, runtime, out_of_memory };
}

template <class F>
Failure capture_failure(F&& f) {
  try {
    f();
    return {};
  } catch (const NonFinitePosition& e) {
    return {failure_kind::non_finite_position, e.what()};
  } catch (const CheckpointError& e) {
    return {failure_kind::checkpoint, e.what()};
  } catch (const std::invalid_argument& e) {
    return {failure_kind::invalid_argument, e.what()};
  } catch (const std::domain_error& e) {
    return {failure_kind::domain_error, e.what()};
  } catch (const std::bad_alloc& e) {
    return {failure_kind::out_of_memory, failure_text(e)};
  } catch (const std::exception& e) {
    return {failure_kind::runtime, e.what()};
  }
}

[[noreturn]] inline void raise_failure(const Failure& f) {
  switch (f.kind) {
    case failure_kind::non_finite_position: throw AgreedError<NonFinitePosition>(f.message);
    case failure_kind::checkpoint: throw AgreedError<CheckpointError>(f.message);
    case failure_kind::invalid_argument: throw AgreedError<std::invalid_argument>(f.message);
    case failure_kind::domain_error: throw AgreedError<std::domain_error>(f.message);
    case failure_kind::out_of_memory: throw AgreedError<OutOfMemory>(f.message);
    default: throw AgreedError<std::runtime_error>(f.message);
  }
}

template <class F>
void collectively(const Communicator& c, F&& f) {
  if (!c.distributed()) {
    f();
    return;
  }
  const Failure all = c.agree(capture_failure(f));
  if (all) raise_failure(all);
}

}  // namespace impsph
