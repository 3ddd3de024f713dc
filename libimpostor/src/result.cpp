// imp_result names and the message sink.
#include <cstdio>

#include "error.h"

namespace impostor::detail {

imp_result ErrorSink::fail(imp_result code, const char* format, ...) {
  if (size_ > 0) {
    va_list args;
    va_start(args, format);
    std::vsnprintf(buffer_, size_, format, args);
    va_end(args);
  }
  return code;
}

}  // namespace impostor::detail

extern "C" const char* imp_result_string(imp_result result) {
  switch (result) {
    case IMP_OK: return "IMP_OK: success";
    case IMP_ERROR_INVALID_ARGUMENT: return "IMP_ERROR_INVALID_ARGUMENT: invalid argument";
    case IMP_ERROR_IO: return "IMP_ERROR_IO: the file could not be opened or mapped";
    case IMP_ERROR_OUT_OF_MEMORY: return "IMP_ERROR_OUT_OF_MEMORY: out of memory";
    case IMP_ERROR_TRUNCATED: return "IMP_ERROR_TRUNCATED: file is truncated";
    case IMP_ERROR_BAD_MAGIC: return "IMP_ERROR_BAD_MAGIC: not a .pcso file";
    case IMP_ERROR_UNSUPPORTED_VERSION:
      return "IMP_ERROR_UNSUPPORTED_VERSION: file version not supported by this reader";
    case IMP_ERROR_CHECKSUM: return "IMP_ERROR_CHECKSUM: checksum mismatch";
    case IMP_ERROR_CORRUPT: return "IMP_ERROR_CORRUPT: inconsistent file contents";
    case IMP_ERROR_LIMIT: return "IMP_ERROR_LIMIT: file exceeds a limit of the open options";
    case IMP_ERROR_OUT_OF_RANGE: return "IMP_ERROR_OUT_OF_RANGE: index out of range";
    case IMP_ERROR_INTERNAL: return "IMP_ERROR_INTERNAL: internal error";
    case IMP_ERROR_SCENE_NOT_COMMITTED:
      return "IMP_ERROR_SCENE_NOT_COMMITTED: the scene changed since its last imp_scene_commit";
  }
  return "unknown imp_result";
}
