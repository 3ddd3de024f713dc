// The contact sheet, built as the module libpcso_contact_sheet.so that contact_sheet_loader.cpp
// opens on first use: Debian's OpenImageIO drags in some 260 shared libraries (FFmpeg, GDAL,
// OpenCV, GStreamer...), which would cost every `pcso` command a second of start-up.
// Levels are tiled by hand into a grey canvas (so the resampling is ours and predictable),
// labels drawn with OpenImageIO's FreeType text, the file written through an in-memory
// IOProxy and then atomically.
#include "contact_sheet.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "atomic_file.h"
#include "texel_encoding.h"

namespace pcso {
namespace {

// Layout, in pixels.
constexpr int kMargin = 8;
constexpr int kGutter = 6;
constexpr int kTitleHeight = 24;
constexpr int kColumnHeader = 36;
constexpr int kRowHeader = 150;
constexpr int kFontSize = 12;
// Grey levels: one channel keeps the file small. The cell background is lighter than empty
// coverage (black) so that each level's extent shows.
constexpr float kBackground = 0.13f;
constexpr float kCellBackground = 0.26f;
constexpr float kText = 0.92f;

class Canvas {
 public:
  Canvas(int width, int height) : width_(width), height_(height), grey_(size_t(width) * height) {
    fill(0, 0, width, height, kBackground);
  }

  void set(int x, int y, float c) {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
    grey_[size_t(y) * width_ + x] = c;
  }

  void fill(int x0, int y0, int w, int h, float c) {
    for (int y = y0; y < y0 + h; ++y) {
      for (int x = x0; x < x0 + w; ++x) set(x, y, c);
    }
  }

  int width() const { return width_; }
  int height() const { return height_; }
  float* data() { return grey_.data(); }

 private:
  int width_, height_;
  std::vector<float> grey_;
};

// The texels of node 0's `level` (`depth`: of its depth channel), row by row.
std::vector<float> decode_level(const imp_asset* asset, const imp_level_info& level, bool depth) {
  const uint32_t w = level.width, h = level.height;
  std::vector<float> texels(size_t(w) * h);
  for (uint32_t y = 0; y < h; ++y) {
    float* row = texels.data() + size_t(y) * w;
    if ((depth ? imp_node_depth_decode_row(asset, 0, level.plane, level.level, y, row)
               : imp_level_decode_row(asset, level.plane, level.level, y, row)) != IMP_OK) {
      throw std::runtime_error("cannot decode a row of plane " + std::to_string(level.plane) +
                               " level " + std::to_string(level.level));
    }
  }
  return texels;
}

// Draws `level` scaled to fit a cell x cell square at (x0, y0), centred: its coverage, or
// (`depth`) its depth channel as d / c, nothing for a level without one.
void draw_level(Canvas& canvas, const imp_asset* asset, const imp_level_info& level, int x0, int y0,
                int cell, bool depth) {
  canvas.fill(x0, y0, cell, cell, kCellBackground);
  imp_depth_info depth_info;
  if (depth && imp_node_get_depth(asset, 0, level.plane, level.level, &depth_info) != IMP_OK) {
    return;
  }
  const uint32_t w = level.width, h = level.height;
  const double scale = double(cell) / std::max(w, h);
  const int dw = std::max(1, int(std::lround(w * scale)));
  const int dh = std::max(1, int(std::lround(h * scale)));
  const int ox = x0 + (cell - dw) / 2, oy = y0 + (cell - dh) / 2;

  const std::vector<float> texels = decode_level(asset, level, false);
  const std::vector<float> moments =
      depth ? decode_level(asset, level, true) : std::vector<float>();
  // Source span of destination pixel i along an axis of n texels drawn over d pixels: at least
  // one texel (nearest when enlarged), the average of the covered texels when shrunk.
  auto span = [](int i, uint32_t n, int d, uint32_t* first, uint32_t* last) {
    *first = std::min(n - 1, uint32_t(uint64_t(i) * n / uint32_t(d)));
    *last = std::min(n, std::max(*first + 1, uint32_t(uint64_t(i + 1) * n / uint32_t(d))));
  };
  for (int j = 0; j < dh; ++j) {
    uint32_t y_first, y_last;
    span(j, h, dh, &y_first, &y_last);
    for (int i = 0; i < dw; ++i) {
      uint32_t x_first, x_last;
      span(i, w, dw, &x_first, &x_last);
      double sum = 0, moment = 0;
      for (uint32_t y = y_first; y < y_last; ++y) {
        for (uint32_t x = x_first; x < x_last; ++x) {
          sum += texels[size_t(y) * w + x];
          if (depth) moment += moments[size_t(y) * w + x];
        }
      }
      const double n = double(y_last - y_first) * double(x_last - x_first);
      const double value = !depth ? sum / n : sum > 0 ? moment / sum : 0.0;
      canvas.set(ox + i, oy + j, std::clamp(float(value), 0.0f, 1.0f));
    }
  }
}

// index + 1 ticks in a row from (x, y), every fifth one longer: a label without a font.
void draw_ticks(Canvas& canvas, int x, int y, uint32_t index, int max_width) {
  const uint32_t count = std::min<uint32_t>(index + 1, uint32_t(std::max(1, max_width / 3)));
  for (uint32_t t = 0; t < count; ++t) {
    const int length = (t + 1) % 5 == 0 ? 12 : 7;
    canvas.fill(x + int(t) * 3, y, 2, length, kText);
  }
}

class Labeller {
 public:
  Labeller(Canvas& canvas, const std::string& font)
      : buffer_(OIIO::ImageSpec(canvas.width(), canvas.height(), 1, OIIO::TypeDesc::FLOAT),
                canvas.data()) {
    std::vector<std::string> candidates;
    if (!font.empty()) {
      candidates.push_back(font);
    } else {
      candidates = {"", "DejaVuSans", "DejaVuSans.ttf", "LiberationSans-Regular", "FreeSans"};
    }
    // A probe on a scratch image, so a failed font leaves no mark on the canvas.
    OIIO::ImageBuf probe(OIIO::ImageSpec(64, 32, 1, OIIO::TypeDesc::FLOAT));
    for (const std::string& name : candidates) {
      if (OIIO::ImageBufAlgo::render_text(probe, 2, 20, "Ag", kFontSize, name)) {
        font_ = name;
        ok_ = true;
        break;
      }
      note_ = probe.geterror();  // read, so OpenImageIO does not report it at exit
    }
    OIIO::geterror();
    if (!ok_ && note_.empty()) note_ = "no font could be loaded";
  }

  bool ok() const { return ok_; }
  const std::string& note() const { return note_; }

  // Text with its baseline at (x, y).
  void text(int x, int y, const std::string& s, int size = kFontSize) {
    if (!ok_) return;
    if (!OIIO::ImageBufAlgo::render_text(buffer_, x, y, s, size, font_,
                                         OIIO::cspan<float>(&kText, 1))) {
      buffer_.geterror();
    }
  }

 private:
  OIIO::ImageBuf buffer_;  // wraps the canvas' pixels
  std::string font_;
  std::string note_;
  bool ok_ = false;
};

std::string fmt(const char* format, double a, double b = 0, double c = 0) {
  char buffer[128];
  std::snprintf(buffer, sizeof buffer, format, a, b, c);
  return buffer;
}

void write_image(const std::string& path, Canvas& canvas) {
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput proxy(bytes);
  auto out = OIIO::ImageOutput::create(path, &proxy);
  if (!out) {
    throw std::runtime_error(path + ": OpenImageIO cannot write this kind of file (" +
                             OIIO::geterror() + ")");
  }
  const bool exr = out->format_name() == std::string("openexr");
  OIIO::ImageSpec spec(canvas.width(), canvas.height(), 1,
                       exr ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::UINT8);
  spec.attribute("png:compressionLevel", 9);  // a sheet is written once and looked at often
  if (!out->supports("ioproxy") || !out->set_ioproxy(&proxy)) {
    throw std::runtime_error(path + ": the " + std::string(out->format_name()) +
                             " writer cannot write to memory; use .png, .tif or .exr");
  }
  if (!out->open(path, spec) || !out->write_image(OIIO::TypeDesc::FLOAT, canvas.data()) ||
      !out->close()) {
    throw std::runtime_error(path + ": " + out->geterror());
  }
  write_file_atomic(path, bytes.data(), bytes.size());
}

ContactSheetReport render_contact_sheet(const imp_asset* asset, const std::string& path,
                                        const ContactSheetOptions& options) {
  imp_asset_info info;
  if (imp_asset_get_info(asset, &info) != IMP_OK) throw std::invalid_argument("no asset");
  const int cell = int(std::clamp<uint32_t>(options.cell_size, 16, 1024));
  // Node 0's levels (the whole mesh): a 2.0 root may store only the coarse ones.
  imp_node_info root{};
  root.struct_size = sizeof root;
  if (imp_asset_get_node(asset, 0, &root) != IMP_OK) throw std::invalid_argument("no node");
  const int planes = int(info.plane_count), first_level = int(root.level_begin),
            levels = int(root.level_end - root.level_begin);
  const int grid_x = kMargin + kRowHeader, grid_y = kMargin + kTitleHeight + kColumnHeader;
  const int64_t width = int64_t(grid_x) + int64_t(levels) * (cell + kGutter) - kGutter + kMargin;
  const int64_t height = int64_t(grid_y) + int64_t(planes) * (cell + kGutter) - kGutter + kMargin;
  if (width * height > (int64_t(1) << 28)) {
    throw std::runtime_error(path + ": a " + std::to_string(width) + "x" + std::to_string(height) +
                             " sheet is too large; use a smaller cell size");
  }
  Canvas canvas{static_cast<int>(width), static_cast<int>(height)};
  Labeller label(canvas, options.font);

  imp_level_info first;
  if (imp_asset_get_level(asset, 0, root.level_begin, &first) != IMP_OK) {
    throw std::invalid_argument("no level");
  }
  imp_depth_info top_depth;  // a level with depth has every level above it with depth
  if (options.depth && imp_node_get_depth(asset, 0, 0, root.level_end - 1, &top_depth) != IMP_OK) {
    throw std::runtime_error(path + ": the asset (format " + std::to_string(info.version_major) +
                             "." + std::to_string(info.version_minor) +
                             ") has no depth channel to draw");
  }
  const std::string source = info.source_name[0] != '\0' ? info.source_name : "impostor";
  label.text(kMargin, kMargin + 16,
             source + ": " + std::to_string(planes) + " planes x " + std::to_string(levels) +
                 " levels, " + encoding_name(first.encoding) +
                 fmt(", covering similarity %.3f", double(info.covering_similarity)) +
                 (options.depth ? "  (depth: black = -h or empty, white = +h)"
                                : "  (white = covered, row 0 at the top)"));

  for (int l = 0; l < levels; ++l) {
    const int x = grid_x + l * (cell + kGutter);
    imp_level_info level;
    if (imp_asset_get_level(asset, 0, uint32_t(first_level + l), &level) != IMP_OK) {
      throw std::invalid_argument("no level");
    }
    if (label.ok()) {
      label.text(x, grid_y - 20, "level " + std::to_string(first_level + l));
      label.text(x, grid_y - 6,
                 first_level + l == 0 ? std::string("silhouette")
                                      : fmt("blur %.3g", double(level.blur_radius)),
                 kFontSize - 1);
    } else {
      draw_ticks(canvas, x, grid_y - 16, uint32_t(first_level + l), cell);
    }
  }
  for (int p = 0; p < planes; ++p) {
    const int y = grid_y + p * (cell + kGutter);
    imp_plane_info plane;
    if (imp_asset_get_plane(asset, uint32_t(p), &plane) != IMP_OK) {
      throw std::invalid_argument("no plane");
    }
    if (label.ok()) {
      char name[32];
      std::snprintf(name, sizeof name, "plane %02d", p);
      // As many of the three lines as the row's height holds.
      label.text(kMargin, y + 14, name);
      if (cell >= 32) {
        label.text(kMargin, y + 30,
                   fmt("n %.2f %.2f %.2f", double(plane.normal[0]), double(plane.normal[1]),
                       double(plane.normal[2])),
                   kFontSize - 1);
      }
      if (cell >= 48) {
        label.text(kMargin, y + 46, fmt("area %.4g", double(plane.covered_area)), kFontSize - 1);
      }
    } else {
      draw_ticks(canvas, kMargin, y + 4, uint32_t(p), kRowHeader - 8);
    }
    for (int l = 0; l < levels; ++l) {
      imp_level_info level;
      if (imp_asset_get_level(asset, uint32_t(p), uint32_t(first_level + l), &level) != IMP_OK) {
        throw std::invalid_argument("no level");
      }
      draw_level(canvas, asset, level, grid_x + l * (cell + kGutter), y, cell, options.depth);
    }
  }

  write_image(path, canvas);
  ContactSheetReport report;
  report.width = uint32_t(width);
  report.height = uint32_t(height);
  report.text_labels = label.ok();
  report.font_note = label.ok() ? "" : label.note();
  return report;
}

}  // namespace

}  // namespace pcso

// The module's one entry point (see contact_sheet_loader.cpp); no exception leaves it.
extern "C" __attribute__((visibility("default"))) int pcso_contact_sheet_v1(
    const imp_asset* asset, const std::string* path, const pcso::ContactSheetOptions* options,
    pcso::ContactSheetReport* report, std::string* error) {
  try {
    *report = pcso::render_contact_sheet(asset, *path, *options);
    return 0;
  } catch (const std::exception& e) {
    *error = e.what();
  } catch (...) {
    *error = *path + ": unknown error while drawing the contact sheet";
  }
  return 1;
}
