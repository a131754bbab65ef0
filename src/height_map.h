// height_map: reads a height map as data (docs/conventions.md "Height maps"): one channel, integers
// scaled to [0, 1] exactly (uint8 / 255, uint16 / 65535), floats as stored, no colour management,
// the size checked against the cap before a single pixel is decoded, NaN and Inf refused.
#pragma once

#include "kiln/kiln.h"

namespace kiln {

struct LoadedHeight {
  HeightField field;
  InputReport report;
};

// Largest side kiln accepts at all (the resample arithmetic of height_normal.comp fits in int32 up
// to this size).
inline constexpr int kMaxSideLimit = 32768;

// Reads request.height_path (or validates request.height_field). Throws Failure(ErrorCode::input).
LoadedHeight load_height(const BakeRequest& request);

// Throws Failure(ErrorCode::input) naming `name` at the first texel that is NaN or infinite.
void check_finite(const HeightField& field, const std::string& name);

}  // namespace kiln
