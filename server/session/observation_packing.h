// The stored form of an observation inside a redo record (redo_record.h): lossless and compact,
// so that a sensor step can be made durable by what the robot sent instead of a snapshot of
// the fused map. A sensor frame's cloud is stored with every 4-byte word XORed with the same
// word of the point before it (neighbouring points share sign, exponent and high bits), as
// byte planes (byte 0 of every word, then byte 1, ...) and zstd level 1; a raw image
// zstd-compressed; a PNG or JPEG as it came. A rendered 640x480 frame (organized XYZ cloud
// 3.7 MB, BGR8 image 0.9 MB) packs to 1.7-2.1 MB in about 6 ms (suite scenes; a real sensor's
// noisier depth packs less well). A frame sent as a depth image stores it in the cloud's place:
// raw depth zstd-compressed, a PNG as it came. A measurement observation is its serialized
// message.
//
// A step packs its frame beside perception and its search (session_step.cc), so that the reply
// does not wait for it.
//
// Form: u8 kind (0 plain, 1 frame) then, plain: the serialized ferret.v1.Observation; frame:
// u64 length + the serialized observation with the cloud's (or depth image's) and image's data
// empty, u64 length + the zstd frame of the cloud's byte planes (or the depth data, zstd for a
// raw encoding), u8 (1: the image data is zstd-compressed) and
// u64 length + the image data. Integers little-endian.
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "ferret/v1/observation.pb.h"

namespace ferret::server {

std::string PackObservation(const v1::Observation& observation);
// DATA_LOSS for bytes that PackObservation did not write, or damaged ones.
absl::StatusOr<v1::Observation> UnpackObservation(std::string_view packed);

}  // namespace ferret::server
