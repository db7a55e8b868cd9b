// A session's perception pipeline, made from its config and what the server's configuration
// gives every session, and one sensor frame taken through it: what a step does with a frame,
// and a restore again with the frame of a redo record.
#pragma once

#include <cstdint>
#include <memory>
#include <string_view>

#include "absl/status/statusor.h"
#include "ferret/v1/session.pb.h"
#include "perception/pipeline.h"
#include "planner/object_search/search_session.h"
#include "server/convert/sensor_frame_convert.h"
#include "server/convert/session_config_convert.h"

namespace ferret::server {

// What every session's perception takes from the server's configuration.
struct PerceptionSetup {
  // The semantic detector, used by sessions whose target names one of its classes.
  perception::YoloOptions semantic;  // model_path empty: none
};

// The pipeline of a session with `config` (`domain` its conversion): the target images are the
// detector's templates. INVALID_ARGUMENT for an image that does not decode or has no texture to
// match, or a target class the semantic model does not have.
absl::StatusOr<std::unique_ptr<perception::Pipeline>> MakePerception(
    const v1::SessionConfig& config, const DomainConfig& domain, const PerceptionSetup& setup);

// `frame` through `perception`: first the track of session object `removed_object` ends (the
// robot took it away; 0: none, and an object without a live track ends nothing), then the
// frame is processed. Returns the frame's measurement with the perceived objects and the
// tracks that ended (Measurement::gone_track_ids), and perception's seconds. A frame the
// pipeline refuses (Pipeline::Check) changes nothing; a later failure (an internal error) may
// leave the pipeline changed: the caller restores the session. `changed` (optional) is set
// once the pipeline is changed. `session_id` names the session in debug logs.
struct PerceivedFrame {
  world::Measurement measurement;
  double seconds = 0.0;
};
absl::StatusOr<PerceivedFrame> PerceiveFrame(perception::Pipeline& perception,
                                             const planner::object_search::SearchSession& domain,
                                             std::uint64_t removed_object, SensorObservation frame,
                                             std::string_view session_id, bool* changed = nullptr);

}  // namespace ferret::server
