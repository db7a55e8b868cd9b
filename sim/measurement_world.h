// MeasurementWorld: a scene's ground truth producing what a perception stack would report, for
// the planner's experiments and tests without rendering (the sensor-level renderer is
// render/scene_renderer.h). Visibility uses the same geometry as the model; on top of it the world
// draws detection scores from configurable distributions, box noise, missed detections, and
// removals that fail for heavy objects.
//
// Object track ids are the scene index + 1 (a robot that tracks objects perfectly); with
// `report_track_ids` off the session must associate by geometry.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "planner/object_search/object_search_model.h"
#include "planner/object_search/search_session.h"
#include "sim/scene.h"
#include "world/measurement.h"
#include "world/rng.h"

namespace ferret::sim {

struct WorldOptions {
  double target_score_mean = 0.8;  // detection scores, clamped to [0, 1]
  double target_score_sd = 0.15;
  double other_score_mean = 0.15;
  double other_score_sd = 0.15;
  double center_noise = 0.005;       // metres, per axis (first sighting fixes the box)
  double yaw_noise = 0.03;           // radians
  double miss_probability = 0.02;    // a visible object not reported
  double min_visible_octants = 1;    // fewer visible octants: not reported
  double heavy_failure = 0.5;        // probability that picking a heavy object fails
  double moveability_movable = 0.9;  // r_move reported for movable objects
  bool report_track_ids = true;

  absl::Status Validate() const;
};

enum class EpisodeOutcome { kRunning, kFound, kWrongDeclaration, kOutOfSteps };
std::string_view ToString(EpisodeOutcome o);

class MeasurementWorld {
 public:
  static absl::StatusOr<std::unique_ptr<MeasurementWorld>> Create(const Scene& scene,
                                                                  const WorldOptions& options,
                                                                  std::uint64_t seed);

  // What the robot perceives in its current configuration.
  world::Measurement Observe();
  // Executes a session's action (moves always succeed; removals of immovable objects fail,
  // of heavy ones with heavy_failure; a declaration ends the episode). `target_track` is the
  // track id of the object a remove/declare refers to (0 for the guess, which is not real).
  void Execute(const planner::object_search::ActionChoice& action, std::uint64_t target_track);

  // The track id (scene index + 1) of the object still standing that a robot acting on
  // `box` (a perceived object's box) takes hold of: the one filling most of the box, else the
  // one whose centre is nearest the box's within `reach` metres; 0 when there is none (a box
  // over empty space, or over an object already taken away).
  std::uint64_t TrackAt(const world::Box& box, double reach = 0.1) const;

  EpisodeOutcome outcome() const { return outcome_; }
  world::ActionOutcome last_outcome() const { return last_outcome_; }
  world::Configuration config() const { return config_; }
  const Scene& scene() const { return scene_; }
  bool removed(int i) const { return (state_.removed >> i) & 1u; }

 private:
  MeasurementWorld(const Scene& scene, const WorldOptions& options, std::uint64_t seed);
  double Normal();  // a standard normal draw

  Scene scene_;
  WorldOptions options_;
  world::Rng rng_;
  std::unique_ptr<planner::object_search::ObjectSearchModel>
      truth_;  // the true objects, for visibility
  planner::object_search::SearchState state_;
  world::Configuration config_;
  world::ActionOutcome last_outcome_ = world::ActionOutcome::kUnspecified;
  EpisodeOutcome outcome_ = EpisodeOutcome::kRunning;
  std::vector<world::Box> reported_;  // the box each object was first reported with
};

}  // namespace ferret::sim
