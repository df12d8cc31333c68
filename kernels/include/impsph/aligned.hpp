#pragma once
// Aligned contiguous storage: every particle field is one of these. And storage that a resize
// leaves uninitialised, for arrays that are written in parallel right after (their pages are then
// first touched by the threads that use them, not zeroed by one).
#include <cstddef>
#include <memory>
#include <new>
#include <utility>
#include <vector>

#include <xsimd/xsimd.hpp>

namespace impsph {

// 64 bytes: a full AVX-512 register / cache line, whatever arch the kernels dispatch to.
inline constexpr std::size_t field_alignment = 64;

template <class T>
using AlignedVector = std::vector<T, xsimd::aligned_allocator<T, field_alignment>>;

// std::allocator, but value-initialisation (vector::resize) leaves trivial types uninitialised.
template <class T>
struct UninitialisedAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitialisedAllocator<U>;
  };
  UninitialisedAllocator() = default;
  template <class U>
  UninitialisedAllocator(const UninitialisedAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

template <class T>
using UninitialisedVector = std::vector<T, UninitialisedAllocator<T>>;

}  // namespace impsph
