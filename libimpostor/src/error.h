// Error reporting inside the library: a result code plus a message written into the
// caller's buffer, and the catch-all that keeps exceptions from crossing the C boundary.
#pragma once

#include <cstdarg>
#include <cstddef>
#include <new>

#include "compiler.h"
#include "impostor/impostor.h"

namespace impostor::detail {

// Writes messages into a caller's (buffer, size); both may be null/0.
class ErrorSink {
 public:
  ErrorSink(char* buffer, size_t size) : buffer_(buffer), size_(buffer ? size : 0) {
    if (size_ > 0) buffer_[0] = '\0';
  }
  // Formats the message and returns `code`, so validators can `return err.fail(...)`.
  imp_result fail(imp_result code, const char* format, ...) PCSO_INTERNAL_PRINTF_FORMAT(3, 4);

 private:
  char* buffer_;
  size_t size_;
};

// Runs `body` (returning imp_result) and maps any escaping exception to a result.
template <class Body>
imp_result guarded(ErrorSink& err, Body&& body) noexcept {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return err.fail(IMP_ERROR_OUT_OF_MEMORY, "out of memory");
  } catch (...) {
    return err.fail(IMP_ERROR_INTERNAL, "internal error (unexpected exception)");
  }
}

template <class Body>
imp_result guarded(Body&& body) noexcept {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return IMP_ERROR_OUT_OF_MEMORY;
  } catch (...) {
    return IMP_ERROR_INTERNAL;
  }
}

}  // namespace impostor::detail
