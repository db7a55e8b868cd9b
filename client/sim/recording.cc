#include "client/sim/recording.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "client/convert/proto_json.h"
#include "client/sensor_frame_packing.h"
#include "perception/image.h"
#include "perception/pcd_io.h"

namespace ferret::client {
namespace {

namespace fs = std::filesystem;

absl::Status WriteFile(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) return absl::InvalidArgumentError(fmt::format("cannot write {}", path.string()));
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(fmt::format("cannot read {}", path.string()));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool IsJpeg(std::string_view bytes) { return bytes.size() > 2 && bytes.substr(0, 2) == "\xFF\xD8"; }

// The wire cloud as perception's (12 or 16 bytes per point, little-endian float32).
absl::StatusOr<perception::PointCloud> Unpack(const v1::PointCloud& c) {
  const bool colour = c.encoding() == v1::PointCloud::ENCODING_XYZRGB_F32;
  if (!colour && c.encoding() != v1::PointCloud::ENCODING_XYZ_F32) {
    return absl::InvalidArgumentError("sensor_frame.cloud has an unknown encoding");
  }
  const std::size_t stride = colour ? 16 : 12;
  if (c.data().size() % stride != 0) {
    return absl::InvalidArgumentError("sensor_frame.cloud's data is not whole points");
  }
  perception::PointCloud out;
  const std::size_t n = c.data().size() / stride;
  out.points.assign(n, Eigen::Vector3f::Zero());
  if (colour) out.rgb.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    float v[4] = {0, 0, 0, 0};
    std::memcpy(v, c.data().data() + i * stride, stride);
    out.points[i] = Eigen::Vector3f(v[0], v[1], v[2]);
    if (colour) std::memcpy(&out.rgb[i], &v[3], sizeof(std::uint32_t));
  }
  if (c.width() != 0 && c.height() != 0 && static_cast<std::size_t>(c.width()) * c.height() == n) {
    out.width = c.width();
    out.height = c.height();
  }
  return out;
}

// The frame's image as a PNG or JPEG file's bytes; "" for none.
absl::StatusOr<std::string> ImageFile(const v1::Image& im) {
  switch (im.encoding()) {
    case v1::Image::ENCODING_PNG:
    case v1::Image::ENCODING_JPEG:
      return im.data();
    case v1::Image::ENCODING_BGR8:
    case v1::Image::ENCODING_RGB8:
    case v1::Image::ENCODING_MONO8: {
      const std::size_t px = static_cast<std::size_t>(im.width()) * im.height();
      const bool mono = im.encoding() == v1::Image::ENCODING_MONO8;
      if (px == 0 || im.data().size() != px * (mono ? 1 : 3)) {
        return absl::InvalidArgumentError("sensor_frame.image's size disagrees with its data");
      }
      perception::Image out;
      out.width = static_cast<int>(im.width());
      out.height = static_cast<int>(im.height());
      out.bgr.assign(px * 3, 0);
      const auto* d = reinterpret_cast<const std::uint8_t*>(im.data().data());
      for (std::size_t i = 0; i < px; ++i) {
        if (mono) {
          out.bgr[3 * i] = out.bgr[3 * i + 1] = out.bgr[3 * i + 2] = d[i];
        } else if (im.encoding() == v1::Image::ENCODING_RGB8) {
          out.bgr[3 * i] = d[3 * i + 2], out.bgr[3 * i + 1] = d[3 * i + 1];
          out.bgr[3 * i + 2] = d[3 * i];
        } else {
          std::memcpy(&out.bgr[3 * i], d + 3 * i, 3);
        }
      }
      return perception::EncodePng(out);
    }
    default:
      return std::string();
  }
}

}  // namespace

absl::StatusOr<RecordingWriter> RecordingWriter::Create(const std::string& dir,
                                                        const v1::SessionConfig& config) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::InvalidArgumentError(fmt::format("cannot create {}: {}", dir, ec.message()));
  // A previous recording's files go first.
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name == "recording.json" || name.rfind("frame_", 0) == 0 || name.rfind("target_", 0) == 0) {
      fs::remove(entry.path(), ec);
    }
  }
  RecordingWriter w;
  w.dir_ = dir;
  v1::SessionConfig stripped = config;
  stripped.mutable_target()->clear_images();
  w.config_json_ = ProtoToJson(stripped);
  for (int i = 0; i < config.target().images_size(); ++i) {
    const std::string& bytes = config.target().images(i);
    const std::string name = fmt::format("target_{}.{}", i, IsJpeg(bytes) ? "jpg" : "png");
    if (absl::Status s = WriteFile(fs::path(dir) / name, bytes); !s.ok()) return s;
    w.target_images_.push_back(name);
  }
  if (absl::Status s = w.WriteIndex(); !s.ok()) return s;
  return w;
}

absl::Status RecordingWriter::Add(const v1::Observation& observation, const v1::Action& answered) {
  if (!observation.has_sensor_frame()) {
    return absl::InvalidArgumentError("only sensor frames are recorded (use --mode sensor)");
  }
  const v1::SensorFrame& f = observation.sensor_frame();
  if (f.has_depth()) {
    return absl::InvalidArgumentError(
        "a recording stores each frame's cloud as PCD; record frames sent as clouds (--frames "
        "cloud)");
  }
  const int k = static_cast<int>(frames_.size()) + 1;
  auto cloud = Unpack(f.cloud());
  if (!cloud.ok()) return cloud.status();
  const std::string cloud_name = fmt::format("frame_{:04d}.pcd", k);
  if (absl::Status s = perception::SavePcd((fs::path(dir_) / cloud_name).string(), *cloud);
      !s.ok()) {
    return s;
  }
  nlohmann::json entry = {{"cloud", cloud_name},
                          {"intrinsics", nlohmann::json::parse(ProtoToJson(f.intrinsics()))},
                          {"camera_pose", nlohmann::json::parse(ProtoToJson(f.camera_pose()))},
                          {"robot", nlohmann::json::parse(ProtoToJson(observation.robot()))},
                          {"stamp", f.stamp()}};
  if (answered.kind_case() != v1::Action::KIND_NOT_SET) {
    entry["answered"] = nlohmann::json::parse(ProtoToJson(answered));
  }
  if (f.has_image()) {
    auto bytes = ImageFile(f.image());
    if (!bytes.ok()) return bytes.status();
    if (!bytes->empty()) {
      const std::string name = fmt::format("frame_{:04d}.{}", k, IsJpeg(*bytes) ? "jpg" : "png");
      if (absl::Status s = WriteFile(fs::path(dir_) / name, *bytes); !s.ok()) return s;
      entry["image"] = name;
    }
  }
  frames_.push_back(entry.dump());
  return WriteIndex();
}

absl::Status RecordingWriter::WriteIndex() const {
  nlohmann::json index = {{"format", kRecordingFormat},
                          {"session_config", nlohmann::json::parse(config_json_)},
                          {"target_images", target_images_},
                          {"frames", nlohmann::json::array()}};
  for (const std::string& f : frames_) index["frames"].push_back(nlohmann::json::parse(f));
  const fs::path tmp = fs::path(dir_) / "recording.json.tmp";
  if (absl::Status s = WriteFile(tmp, index.dump(1) + "\n"); !s.ok()) return s;
  std::error_code ec;
  fs::rename(tmp, fs::path(dir_) / "recording.json", ec);
  if (ec)
    return absl::InvalidArgumentError(fmt::format("cannot write the index: {}", ec.message()));
  return absl::OkStatus();
}

absl::StatusOr<Recording> LoadRecording(const std::string& dir) {
  const fs::path index_path = fs::path(dir) / "recording.json";
  if (!fs::exists(index_path)) {
    return absl::NotFoundError(fmt::format("no recording.json in {}", dir));
  }
  auto text = ReadFile(index_path);
  if (!text.ok()) return text.status();
  const nlohmann::json index = nlohmann::json::parse(*text, nullptr, false);
  if (!index.is_object() || index.value("format", "") != kRecordingFormat) {
    return absl::InvalidArgumentError(fmt::format(
        "{} is not a recording index (\"format\": \"{}\")", index_path.string(), kRecordingFormat));
  }
  Recording r;
  if (index.contains("session_config")) {
    if (absl::Status s = ProtoFromJson(index["session_config"].dump(), "session_config", &r.config);
        !s.ok()) {
      return s;
    }
  }
  for (const auto& name : index.value("target_images", nlohmann::json::array())) {
    auto bytes = ReadFile(fs::path(dir) / name.get<std::string>());
    if (!bytes.ok()) return bytes.status();
    r.config.mutable_target()->add_images(*std::move(bytes));
  }
  const nlohmann::json frames = index.value("frames", nlohmann::json::array());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const nlohmann::json& e = frames[k];
    const std::string what = fmt::format("frames[{}]", k);
    if (!e.is_object() || !e.contains("cloud") || !e["cloud"].is_string()) {
      return absl::InvalidArgumentError(what + " names no cloud");
    }
    v1::Observation o;
    if (e.contains("robot")) {
      if (absl::Status s = ProtoFromJson(e["robot"].dump(), what + ".robot", o.mutable_robot());
          !s.ok()) {
        return s;
      }
    }
    v1::SensorFrame* f = o.mutable_sensor_frame();
    auto cloud = perception::LoadPcd((fs::path(dir) / e["cloud"].get<std::string>()).string());
    if (!cloud.ok()) {
      return absl::InvalidArgumentError(
          fmt::format("{}.cloud: {}", what, std::string(cloud.status().message())));
    }
    const bool coloured = !cloud->rgb.empty();
    const std::uint32_t width = cloud->organized() ? cloud->width : 0;
    const std::uint32_t height = cloud->organized() ? cloud->height : 0;
    *f->mutable_cloud() = coloured ? PackXyzRgb(cloud->points, cloud->rgb, width, height)
                          : cloud->organized() ? PackXyzOrganized(cloud->points, width, height)
                                               : PackXyz(cloud->points);
    if (e.contains("image") && e["image"].is_string() && !e["image"].get<std::string>().empty()) {
      auto bytes = ReadFile(fs::path(dir) / e["image"].get<std::string>());
      if (!bytes.ok()) return bytes.status();
      f->mutable_image()->set_encoding(IsJpeg(*bytes) ? v1::Image::ENCODING_JPEG
                                                      : v1::Image::ENCODING_PNG);
      f->mutable_image()->set_data(*std::move(bytes));
    }
    if (e.contains("intrinsics")) {
      if (absl::Status s =
              ProtoFromJson(e["intrinsics"].dump(), what + ".intrinsics", f->mutable_intrinsics());
          !s.ok()) {
        return s;
      }
    }
    if (!e.contains("camera_pose")) return absl::InvalidArgumentError(what + " has no camera_pose");
    if (absl::Status s =
            ProtoFromJson(e["camera_pose"].dump(), what + ".camera_pose", f->mutable_camera_pose());
        !s.ok()) {
      return s;
    }
    f->set_stamp(e.value("stamp", 0.0));
    v1::Action answered;
    if (e.contains("answered")) {
      if (absl::Status s = ProtoFromJson(e["answered"].dump(), what + ".answered", &answered);
          !s.ok()) {
        return s;
      }
    }
    r.frames.push_back(std::move(o));
    r.answered.push_back(std::move(answered));
  }
  if (r.frames.empty()) return absl::InvalidArgumentError(index_path.string() + " has no frames");
  return r;
}

}  // namespace ferret::client
