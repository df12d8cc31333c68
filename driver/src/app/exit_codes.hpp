#pragma once
// The process exit codes of impsph.
namespace impsph::exit_code {

inline constexpr int ok = 0;
inline constexpr int failure = 1;    // I/O and other runtime errors
inline constexpr int bad_input = 2;  // invalid options, values or checkpoints
inline constexpr int diverged = 3;   // non-finite values or density <= 0
inline constexpr int suspect = 4;    // finished, but not to the accuracy asked (files complete)
inline constexpr int interrupted = 130;

}  // namespace impsph::exit_code
