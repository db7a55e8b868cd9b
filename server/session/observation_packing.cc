#include "server/session/observation_packing.h"

#include <google/protobuf/field_mask.pb.h>
#include <google/protobuf/util/field_mask_util.h>
#include <zstd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>

namespace ferret::server {
namespace {

constexpr char kPlain = 0;
constexpr char kFrame = 1;
// Far above what the wire limits let in (4,000,000 points of 16 bytes).
constexpr unsigned long long kMaxUnpacked = 256ull << 20;

absl::Status Damaged() { return absl::DataLossError("a packed observation is damaged"); }

void PutU64(std::string& out, std::uint64_t v) {
  char bytes[sizeof(v)];
  std::memcpy(bytes, &v, sizeof(v));
  out.append(bytes, sizeof(v));
}

void PutBytes(std::string& out, std::string_view bytes) {
  PutU64(out, bytes.size());
  out.append(bytes);
}

bool TakeBytes(std::string_view& in, std::string_view* bytes) {
  std::uint64_t n = 0;
  if (in.size() < sizeof(n)) return false;
  std::memcpy(&n, in.data(), sizeof(n));
  in.remove_prefix(sizeof(n));
  if (n > in.size()) return false;
  *bytes = in.substr(0, n);
  in.remove_prefix(n);
  return true;
}

std::string Compress(std::string_view in) {
  std::string out(ZSTD_compressBound(in.size()), '\0');
  const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 1);
  // Cannot fail with a bound-sized output and a valid level.
  out.resize(ZSTD_isError(n) ? 0 : n);
  return out;
}

absl::StatusOr<std::string> Decompress(std::string_view in) {
  const unsigned long long size = ZSTD_getFrameContentSize(in.data(), in.size());
  if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN || size > kMaxUnpacked) {
    return Damaged();
  }
  std::string out(size, '\0');
  const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
  if (ZSTD_isError(n) || n != size) return Damaged();
  return out;
}

// Words (4 bytes) per point of a cloud encoding: a word is XORed with the same coordinate of
// the point before it.
std::size_t Stride(v1::PointCloud::Encoding encoding) {
  switch (encoding) {
    case v1::PointCloud::ENCODING_XYZ_F32:
      return 3;
    case v1::PointCloud::ENCODING_XYZRGB_F32:
      return 4;
    default:
      return 1;
  }
}

std::uint32_t Word(const char* p) {
  std::uint32_t w = 0;
  std::memcpy(&w, p, sizeof(w));
  return w;
}

// The planes of `data`: every word XORed with the one `stride` words before it, then byte k
// of every word for k = 0..3, then the bytes after the last whole word. Appended to `out` as
// u64 length + their zstd frame, compressed a slice of planes at a time: neither the planes
// (a cloud's size) nor a bound-sized output buffer exist whole.
void PutPlanes(std::string& out, std::string_view data, std::size_t stride) {
  const std::size_t words = data.size() / 4;
  const std::size_t length_at = out.size();
  PutU64(out, 0);  // the frame's length, once known
  const std::size_t frame_at = out.size();
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, 1);
  ZSTD_CCtx_setPledgedSrcSize(cctx, data.size());  // the frame records its content size
  constexpr std::size_t kSlice = std::size_t{64} << 10;
  std::string slice;
  slice.reserve(kSlice);
  // Room for what a frame usually packs to (about half), grown by half when it packs to more.
  out.resize(frame_at + data.size() / 2 + ZSTD_CStreamOutSize());
  std::size_t written = frame_at;
  const auto feed = [&](std::string_view in, ZSTD_EndDirective mode) {
    ZSTD_inBuffer input{in.data(), in.size(), 0};
    for (;;) {
      if (out.size() - written < ZSTD_CStreamOutSize()) {
        out.resize(std::max(out.size() * 3 / 2, written + ZSTD_CStreamOutSize()));
      }
      ZSTD_outBuffer output{out.data() + written, out.size() - written, 0};
      const std::size_t left = ZSTD_compressStream2(cctx, &output, &input, mode);
      written += output.pos;
      // Errors cannot happen with a valid level and context; an empty frame shows one.
      if (ZSTD_isError(left)) return false;
      if (mode == ZSTD_e_end ? left == 0 : input.pos == input.size) return true;
    }
  };
  bool ok = true;
  const char* d = data.data();
  for (std::size_t k = 0; k < 4 && ok; ++k) {
    for (std::size_t begin = 0; begin < words && ok; begin += kSlice) {
      const std::size_t end = std::min(words, begin + kSlice);
      slice.resize(end - begin);
      char* plane = slice.data();  // words begin..end
      std::size_t i = begin;
      for (; i < std::min(end, stride); ++i) {
        plane[i - begin] = static_cast<char>(Word(d + 4 * i) >> (8 * k));
      }
      for (; i < end; ++i) {
        plane[i - begin] =
            static_cast<char>((Word(d + 4 * i) ^ Word(d + 4 * (i - stride))) >> (8 * k));
      }
      ok = feed(slice, ZSTD_e_continue);
    }
  }
  ok = ok && feed(data.substr(4 * words), ZSTD_e_end);
  ZSTD_freeCCtx(cctx);
  if (!ok) written = frame_at;
  out.resize(written);
  const std::uint64_t n = written - frame_at;
  std::memcpy(out.data() + length_at, &n, sizeof(n));
}

std::string FromPlanes(std::string_view planes, std::size_t stride) {
  const std::size_t words = planes.size() / 4;
  std::string out(planes.size(), '\0');
  for (std::size_t i = 0; i < words; ++i) {
    std::uint32_t w = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      w |= static_cast<std::uint32_t>(static_cast<unsigned char>(planes[k * words + i])) << (8 * k);
    }
    if (i >= stride) w ^= Word(out.data() + 4 * (i - stride));
    std::memcpy(out.data() + 4 * i, &w, sizeof(w));
  }
  std::memcpy(out.data() + 4 * words, planes.data() + 4 * words, planes.size() - 4 * words);
  return out;
}

// The paths of `message`'s fields under `prefix`, into the messages of a sensor frame that are
// set, but for the bulk `data` of its cloud, depth image and image.
void FramePaths(const google::protobuf::Message& message, const std::string& prefix, bool in_frame,
                google::protobuf::FieldMask* mask) {
  const google::protobuf::Descriptor* d = message.GetDescriptor();
  const google::protobuf::Reflection* r = message.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const google::protobuf::FieldDescriptor* f = d->field(i);
    if (in_frame && f->name() == "data") continue;
    const bool singular_message =
        f->type() == google::protobuf::FieldDescriptor::TYPE_MESSAGE && !f->is_repeated();
    // A path to an unset message would set it (a frame's cloud or depth image tells which it
    // carries).
    if (singular_message && !r->HasField(message, f)) continue;
    if (singular_message && (in_frame || f->message_type() == v1::SensorFrame::descriptor())) {
      FramePaths(r->GetMessage(message, f), prefix + f->name() + ".", true, mask);
    } else {
      mask->add_paths(prefix + f->name());
    }
  }
}

// The observation without its frame's bulk data (what is compressed apart), copied field by
// field: a copy of the whole would first copy megabytes.
v1::Observation WithoutBulk(const v1::Observation& observation) {
  google::protobuf::FieldMask mask;
  FramePaths(observation, "", false, &mask);
  v1::Observation rest;
  google::protobuf::util::FieldMaskUtil::MergeMessageTo(observation, mask, {}, &rest);
  return rest;
}

bool IsRaw(v1::Image::Encoding e) {
  return e != v1::Image::ENCODING_PNG && e != v1::Image::ENCODING_JPEG;
}
bool IsRaw(v1::DepthImage::Encoding e) { return e != v1::DepthImage::ENCODING_PNG16_MM; }

}  // namespace

std::string PackObservation(const v1::Observation& observation) {
  std::string out;
  if (!observation.has_sensor_frame()) {
    out.push_back(kPlain);
    out += observation.SerializeAsString();
    return out;
  }
  const v1::SensorFrame& frame = observation.sensor_frame();
  out.push_back(kFrame);
  PutBytes(out, WithoutBulk(observation).SerializeAsString());
  if (frame.has_depth()) {
    PutBytes(out, IsRaw(frame.depth().encoding()) ? Compress(frame.depth().data())
                                                  : frame.depth().data());
  } else {
    PutPlanes(out, frame.cloud().data(), Stride(frame.cloud().encoding()));
  }
  const bool compress_image = frame.has_image() && IsRaw(frame.image().encoding());
  out.push_back(compress_image ? 1 : 0);
  PutBytes(out, compress_image ? Compress(frame.image().data()) : frame.image().data());
  return out;
}

absl::StatusOr<v1::Observation> UnpackObservation(std::string_view packed) {
  if (packed.empty()) return Damaged();
  const char kind = packed.front();
  packed.remove_prefix(1);
  v1::Observation observation;
  if (kind == kPlain) {
    if (!observation.ParseFromArray(packed.data(), static_cast<int>(packed.size()))) {
      return Damaged();
    }
    return observation;
  }
  std::string_view rest, cloud, image;
  if (kind != kFrame || !TakeBytes(packed, &rest) || !TakeBytes(packed, &cloud) || packed.empty()) {
    return Damaged();
  }
  const char image_compressed = packed.front();
  packed.remove_prefix(1);
  if (!TakeBytes(packed, &image) || !packed.empty() || image_compressed > 1 ||
      !observation.ParseFromArray(rest.data(), static_cast<int>(rest.size())) ||
      !observation.has_sensor_frame()) {
    return Damaged();
  }
  v1::SensorFrame* frame = observation.mutable_sensor_frame();
  if (frame->has_depth()) {
    if (!IsRaw(frame->depth().encoding())) {
      frame->mutable_depth()->set_data(std::string(cloud));
    } else {
      auto depth = Decompress(cloud);
      if (!depth.ok()) return depth.status();
      frame->mutable_depth()->set_data(*std::move(depth));
    }
  } else {
    auto planes = Decompress(cloud);
    if (!planes.ok()) return planes.status();
    frame->mutable_cloud()->set_data(FromPlanes(*planes, Stride(frame->cloud().encoding())));
  }
  if (!frame->has_image()) {
    if (!image.empty()) return Damaged();
  } else if (image_compressed == 1) {
    auto pixels = Decompress(image);
    if (!pixels.ok()) return pixels.status();
    frame->mutable_image()->set_data(*std::move(pixels));
  } else {
    frame->mutable_image()->set_data(std::string(image));
  }
  return observation;
}

}  // namespace ferret::server
