// Whether this test binary is built with AddressSanitizer or ThreadSanitizer, which make
// memory use and stack frames larger than a plain build's (GCC defines __SANITIZE_*__, Clang
// answers __has_feature).
#pragma once

namespace pcso::test {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

}  // namespace pcso::test
