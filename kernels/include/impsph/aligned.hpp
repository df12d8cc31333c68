#pragma once
// Aligned contiguous storage: every particle field is one of these.
#include <cstddef>
#include <vector>

#include <xsimd/xsimd.hpp>

namespace impsph {

// 64 bytes: a full AVX-512 register / cache line, whatever arch the kernels dispatch to.
inline constexpr std::size_t field_alignment = 64;

template <class T>
using AlignedVector = std::vector<T, xsimd::aligned_allocator<T, field_alignment>>;

}  // namespace impsph
