// Procedural textures for the sensor-level simulator: object faces get busy patterns (shapes,
// stripes and printed words, rich in SIFT keypoints, different per face and per object);
// furniture, walls and the floor get faint noise, so that the detector has little to match
// there, as on real furniture.
#pragma once

#include <cstdint>

#include "perception/image.h"

namespace ferret::sim {

enum class TextureStyle { kRich, kPlain };

// A square BGR texture of `size` pixels; the same seed gives the same texture.
perception::Image MakeTexture(std::uint64_t seed, TextureStyle style, int size);

}  // namespace ferret::sim
