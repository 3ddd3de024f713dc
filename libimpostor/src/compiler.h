// Compiler hints of the library's own sources, in one private header (never included by the
// public ones): the names carry a prefix no user of impostor.h shares.
#pragma once

#if defined(__GNUC__)
// Out of line: rare paths kept out of the hot function's code.
#define PCSO_INTERNAL_NOINLINE __attribute__((noinline))
// Always inlined into the caller: the hot path's small pieces, one copy per instantiation.
#define PCSO_INTERNAL_ALWAYS_INLINE inline __attribute__((always_inline))
// The same for a lambda (after its parameter list).
#define PCSO_INTERNAL_LAMBDA_ALWAYS_INLINE __attribute__((always_inline))
// printf-style argument checking of a formatting function.
#define PCSO_INTERNAL_PRINTF_FORMAT(fmt_index, args_index) \
  __attribute__((format(printf, fmt_index, args_index)))
#else
#define PCSO_INTERNAL_NOINLINE
#define PCSO_INTERNAL_ALWAYS_INLINE inline
#define PCSO_INTERNAL_LAMBDA_ALWAYS_INLINE
#define PCSO_INTERNAL_PRINTF_FORMAT(fmt_index, args_index)
#endif
