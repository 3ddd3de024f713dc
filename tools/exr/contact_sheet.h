// A contact sheet of an impostor: every plane (rows) and level (columns) in one labelled
// picture, for a quick look at a bake. Written with OpenImageIO (any format it writes, by the
// file extension: .png, .jpg, .tif, .exr); this header includes no OpenImageIO.
#pragma once

#include <cstdint>
#include <string>

#include "impostor/impostor.h"

namespace pcso {

struct ContactSheetOptions {
  uint32_t cell_size = 128;  // pixels of the longer side of every level's cell
  // A font name or .ttf path for the labels; empty tries OpenImageIO's default and then
  // DejaVu Sans. When no font loads, labels fall back to tick marks (index + 1 ticks, every
  // fifth one longer) and the sheet is still written.
  std::string font;
  // Draw the depth channel (format 2.2) instead of the coverage: d / c, the occluders' mean
  // depth along the normal mapped from [-h, h] to [0, 1] (format/SPEC.md, "Depth"), black where
  // nothing is covered; levels without depth stay empty cells. Refused for a file without one.
  bool depth = false;
};

struct ContactSheetReport {
  uint32_t width = 0, height = 0;  // pixels
  bool text_labels = false;        // false: the tick-mark fallback was used
  std::string font_note;           // why text labels were not drawn, when they were not
};

// Renders the sheet of an open asset and writes it to `path` atomically. Each level is scaled
// to fit its cell (area-averaged when shrunk, nearest texel when enlarged; with `depth`, the
// sums of d and of c divided), coverage 1 is white, row 0 of each level at the top. Throws
// std::runtime_error naming the path.
ContactSheetReport write_contact_sheet(const imp_asset* asset, const std::string& path,
                                       const ContactSheetOptions& options = {});

}  // namespace pcso
