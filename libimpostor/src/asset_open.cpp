// Opening and closing assets: the C entry points around the mapping and the validator.
#include <memory>
#include <string>

#include "asset.h"
#include "asset_validate.h"
#include "error.h"

using impostor::detail::ErrorSink;
using impostor::detail::guarded;

namespace {

// Validates an image already placed in `asset` and hands it out.
imp_result finish_open(std::unique_ptr<imp_asset> asset, const imp_open_options* options,
                       imp_asset** out_asset, ErrorSink& err) {
  impostor::detail::OpenLimits limits;
  if (imp_result r = resolve_open_options(options, limits, err); r != IMP_OK) return r;
  if (imp_result r = validate_and_unpack(*asset, limits, err); r != IMP_OK) return r;
  *out_asset = asset.release();
  return IMP_OK;
}

}  // namespace

extern "C" imp_result imp_asset_open_file(const char* path, const imp_open_options* options,
                                          imp_asset** out_asset, char* err_buffer,
                                          size_t err_size) {
  ErrorSink err(err_buffer, err_size);
  if (out_asset == nullptr) {
    return err.fail(IMP_ERROR_INVALID_ARGUMENT, "imp_asset_open_file: out_asset is NULL");
  }
  *out_asset = nullptr;
  if (path == nullptr) {
    return err.fail(IMP_ERROR_INVALID_ARGUMENT, "imp_asset_open_file: path is NULL");
  }
  return guarded(err, [&] {
    auto asset = std::make_unique<imp_asset>();
    std::string error;
    if (!asset->mapping.open(path, error)) return err.fail(IMP_ERROR_IO, "%s", error.c_str());
    asset->bytes = asset->mapping.data();
    asset->size = asset->mapping.size();
    const imp_result r = finish_open(std::move(asset), options, out_asset, err);
    if (r != IMP_OK && err_buffer != nullptr && err_size > 0) {
      // Name the file: "teapot.pcso: level 3 of plane 2: ...".
      const std::string message = std::string(path) + ": " + err_buffer;
      err.fail(r, "%s", message.c_str());
    }
    return r;
  });
}

extern "C" imp_result imp_asset_open_memory(const void* data, size_t size,
                                            const imp_open_options* options, imp_asset** out_asset,
                                            char* err_buffer, size_t err_size) {
  ErrorSink err(err_buffer, err_size);
  if (out_asset == nullptr) {
    return err.fail(IMP_ERROR_INVALID_ARGUMENT, "imp_asset_open_memory: out_asset is NULL");
  }
  *out_asset = nullptr;
  if (data == nullptr && size != 0) {
    return err.fail(IMP_ERROR_INVALID_ARGUMENT,
                    "imp_asset_open_memory: data is NULL but size is %zu", size);
  }
  return guarded(err, [&] {
    auto asset = std::make_unique<imp_asset>();
    asset->bytes = static_cast<const unsigned char*>(data);
    asset->size = size;
    return finish_open(std::move(asset), options, out_asset, err);
  });
}

extern "C" void imp_asset_close(imp_asset* asset) {
  delete asset;
}

extern "C" imp_result imp_asset_verify_payloads(const imp_asset* asset, char* err_buffer,
                                                size_t err_size) {
  ErrorSink err(err_buffer, err_size);
  if (asset == nullptr) {
    return err.fail(IMP_ERROR_INVALID_ARGUMENT, "imp_asset_verify_payloads: asset is NULL");
  }
  return guarded(err, [&] { return impostor::detail::verify_payloads(*asset, err); });
}
