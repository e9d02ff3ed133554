// The default verification boxes of `bumpless verify` (without --box): data/verification/
// boxes.toml, built into the program (apps/CMakeLists.txt generates default_boxes.cc), read by
// bumpless_io's box reader (bumpless/io/verification_boxes.h).
#pragma once

#include <string_view>

namespace bumpless::app {

/// data/verification/boxes.toml as it was at build time (the command's default boxes).
std::string_view DefaultVerificationBoxesToml();

/// Display name of the built-in copy.
inline constexpr const char* kDefaultBoxesName = "built-in data/verification/boxes.toml";

}  // namespace bumpless::app
