#include "server/session/session_perception.h"

#include <algorithm>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "perception/image.h"

namespace ferret::server {
namespace {

// The tracks that end with session object `object_id` (Pipeline::ObjectRemoved).
std::vector<std::uint64_t> RetireTrack(perception::Pipeline& perception,
                                       const planner::object_search::SearchSession& domain,
                                       std::uint64_t object_id, std::string_view session_id) {
  if (object_id == 0) return {};
  for (const planner::object_search::TrackedObject& o : domain.objects()) {
    if (o.id != object_id || o.track_id == 0) continue;
    auto ended = perception.ObjectRemoved(o.track_id);
    if (!ended.ok()) {
      spdlog::debug("session {}: object {} removed: {}", session_id, object_id,
                    std::string(ended.status().message()));
      return {};
    }
    if (ended->size() > 1) {
      spdlog::debug("session {}: object {} removed: its track and the tracks inside it end: {}",
                    session_id, object_id, fmt::join(*ended, ", "));
    }
    return *std::move(ended);
  }
  return {};
}

void LogObjects(const perception::PipelineResult& perceived, std::string_view session_id) {
  for (const perception::PerceivedObject& o : perceived.objects) {
    const world::Box& b = o.measurement.box;
    spdlog::debug(
        "session {}: track {} at ({:.2f}, {:.2f}, {:.2f}) size {:.2f} x {:.2f} x {:.2f}, "
        "octants {:#04x}, detection {:.2f} (sift {:.2f}, colour distance {:.2f}), r_move "
        "{:.2f}",
        session_id, o.measurement.track_id, b.center.x(), b.center.y(), b.center.z(), b.extents.x(),
        b.extents.y(), b.extents.z(), o.measurement.visible_octants,
        o.measurement.detection_probability, o.detection.sift, o.detection.colour_distance,
        o.measurement.moveability);
  }
  for (const perception::Tracker::Merge& m : perceived.merged) {
    spdlog::debug("session {}: track {} ends as a part of track {}", session_id, m.part, m.into);
  }
}

}  // namespace

absl::StatusOr<std::unique_ptr<perception::Pipeline>> MakePerception(
    const v1::SessionConfig& config, const DomainConfig& d, const PerceptionSetup& setup) {
  std::vector<perception::Image> targets;
  for (int i = 0; i < config.target().images_size(); ++i) {
    auto image =
        perception::DecodeImage(config.target().images(i), perception::ImageEncoding::kPng, 0, 0);
    if (!image.ok()) {
      return absl::InvalidArgumentError(
          fmt::format("target.images[{}]: {}", i, std::string(image.status().message())));
    }
    targets.push_back(*std::move(image));
  }
  perception::PipelineOptions options;
  if (!setup.semantic.model_path.empty() && !config.target().class_name().empty()) {
    const auto& names = setup.semantic.class_names;
    if (std::find(names.begin(), names.end(), config.target().class_name()) == names.end()) {
      return absl::InvalidArgumentError(fmt::format(
          "target.class_name '{}' is not a class of the server's semantic model ({} classes, "
          "e.g. '{}'); leave it empty to detect with the target images alone",
          config.target().class_name(), names.size(), names.empty() ? "" : names.front()));
    }
    options.semantic = setup.semantic;
    options.target_class = config.target().class_name();
  }
  auto pipeline = perception::Pipeline::Create(d.workspace, options, targets);
  if (!pipeline.ok()) {
    return absl::Status(pipeline.status().code(),
                        fmt::format("perception: {}", std::string(pipeline.status().message())));
  }
  return pipeline;
}

absl::StatusOr<PerceivedFrame> PerceiveFrame(perception::Pipeline& perception,
                                             const planner::object_search::SearchSession& domain,
                                             std::uint64_t removed_object, SensorObservation frame,
                                             std::string_view session_id, bool* changed) {
  // A frame perception refuses changes nothing, the removed object's track included.
  if (absl::Status s = perception.Check(frame.frame); !s.ok()) return s;
  if (changed != nullptr) *changed = true;
  std::vector<std::uint64_t> gone = RetireTrack(perception, domain, removed_object, session_id);
  auto perceived = perception.Process(frame.frame);
  if (!perceived.ok()) return perceived.status();
  if (spdlog::should_log(spdlog::level::debug)) LogObjects(*perceived, session_id);
  for (const perception::Tracker::Merge& m : perceived->merged) gone.push_back(m.part);
  PerceivedFrame out;
  out.measurement = std::move(frame.measurement);
  out.measurement.objects = perceived->Measurements();
  out.measurement.gone_track_ids = std::move(gone);
  out.seconds = perceived->timings.total_ms / 1000.0;
  return out;
}

}  // namespace ferret::server
