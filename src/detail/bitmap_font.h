#pragma once
// Private to the library: a 5x7 bitmap font, for the evaluation's plot
// (src/studies/eval_plot.cpp): labels without a font library.
#include "cloudsdf/render.h"  // Image

#include <cstdint>
#include <string>

namespace cloudsdf::detail {

/// Draw text with the built-in 5x7 bitmap font (upper-case letters, digits,
/// and . , : ; % = + - / ( ) < > ^ _ [ ] *; lower case is drawn as upper
/// case), top-left corner at (x, y), each font pixel `scale` pixels wide.
/// `vertical` draws bottom-to-top (for a y-axis label).
void drawText(Image& image, int x, int y, const std::string& text, int scale,
              std::uint8_t r, std::uint8_t g, std::uint8_t b, bool vertical = false);
/// Width in pixels of `text` drawn at `scale`.
int textWidth(const std::string& text, int scale);

}  // namespace cloudsdf::detail
