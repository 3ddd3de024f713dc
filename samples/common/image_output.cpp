#include "image_output.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "atomic_file.h"

namespace pcso::samples {
namespace {

// Encodes in memory, then replaces the file atomically.
void write_image(const std::string& path, const OIIO::ImageSpec& spec, OIIO::TypeDesc data_type,
                 const void* data) {
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput proxy(bytes);
  auto out = OIIO::ImageOutput::create(path, &proxy);
  if (!out) {
    throw std::runtime_error(path + ": OpenImageIO cannot write this kind of file (" +
                             OIIO::geterror() + ")");
  }
  if (!out->supports("ioproxy") || !out->set_ioproxy(&proxy)) {
    throw std::runtime_error(path + ": the " + std::string(out->format_name()) +
                             " writer cannot write to memory");
  }
  if (!out->open(path, spec) || !out->write_image(data_type, data) || !out->close()) {
    throw std::runtime_error(path + ": " + out->geterror());
  }
  write_file_atomic(path, bytes.data(), bytes.size());
}

float srgb_encode(float linear) {
  const float x = std::clamp(linear, 0.0f, 1.0f);
  return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.0f / 2.4f) - 0.055f;
}

}  // namespace

void write_exr(const std::string& path, int width, int height,
               const std::vector<std::string>& channels, const std::vector<float>& pixels) {
  const int nc = static_cast<int>(channels.size());
  if (pixels.size() !=
      static_cast<size_t>(width) * static_cast<size_t>(height) * static_cast<size_t>(nc)) {
    throw std::invalid_argument(path + ": pixel buffer does not match the image size");
  }
  OIIO::ImageSpec spec(width, height, nc, OIIO::TypeDesc::FLOAT);
  spec.channelnames = channels;
  spec.alpha_channel = -1;
  spec.attribute("compression", "zip");
  write_image(path, spec, OIIO::TypeDesc::FLOAT, pixels.data());
}

std::vector<float> read_exr_channel(const std::string& path, const std::string& channel, int width,
                                    int height) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw std::runtime_error(path + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width != width || spec.height != height) {
    throw std::runtime_error(path + ": the image is " + std::to_string(spec.width) + "x" +
                             std::to_string(spec.height) + ", not " + std::to_string(width) + "x" +
                             std::to_string(height));
  }
  const int index = spec.channelindex(channel);
  if (index < 0) throw std::runtime_error(path + ": no channel '" + channel + "'");
  std::vector<float> out(static_cast<size_t>(width) * static_cast<size_t>(height));
  if (!in->read_image(0, 0, index, index + 1, OIIO::TypeDesc::FLOAT, out.data())) {
    throw std::runtime_error(path + ": " + in->geterror());
  }
  return out;
}

void write_png(const std::string& path, int width, int height, int channels,
               const std::vector<float>& pixels, bool srgb) {
  const size_t count =
      static_cast<size_t>(width) * static_cast<size_t>(height) * static_cast<size_t>(channels);
  if (pixels.size() != count) {
    throw std::invalid_argument(path + ": pixel buffer does not match the image size");
  }
  std::vector<unsigned char> bytes(count);
  for (size_t i = 0; i < count; ++i) {
    const float v = srgb ? srgb_encode(pixels[i]) : std::clamp(pixels[i], 0.0f, 1.0f);
    bytes[i] = static_cast<unsigned char>(std::lround(255.0f * v));
  }
  OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
  spec.attribute("png:compressionLevel", 9);
  write_image(path, spec, OIIO::TypeDesc::UINT8, bytes.data());
}

}  // namespace pcso::samples
