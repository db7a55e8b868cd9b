// Pipeline: Algorithm 7 of the GPOMCP appendix for one search session: a sensor frame in, the
// object measurements the planner's SearchSession takes out.
//
// Process(frame) runs, each stage a function of its own file with its own options:
//  1. checks (registration.h needs an organized cloud within the limits; an image must have
//     the cloud's size);
//  2. scan matching of the frame to the furniture and the floor from the reported base pose;
//  3. fusion into the session's voxel map (carving what the frame sees through), unless scan
//     matching could not pin the pose down: such a frame is not fused;
//  4. segmentation of the fused map (of the frame alone when it was not fused) on the
//     workspace's supports;
//  5. an upright box per cluster and the octants the current frame shows;
//  6. association of the boxes to stable track ids;
//  7. the detector's score on each visible object's masked image crop (0 without an image or
//     target images: the planner then never sees a detection), averaged with the semantic
//     detector's when one is configured;
//  8. move-ability from the base poses visited so far.
// Only objects with at least one visible octant are reported. Errors are statuses: PCL and
// OpenCV exceptions never escape.
//
// Thread-safety: none (one Process at a time per session).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "perception/association.h"
#include "perception/fusion.h"
#include "perception/moveability.h"
#include "perception/object_box.h"
#include "perception/registration.h"
#include "perception/segmentation.h"
#include "perception/sift_detector.h"
#include "perception/yolo_detector.h"
#include "world/measurement.h"
#include "world/workspace.h"

namespace ferret::perception {

struct PipelineOptions {
  CloudLimits limits;
  ImageLimits image_limits;
  RegistrationOptions registration;
  FusionOptions fusion;
  SegmentationOptions segmentation;
  VisibilityOptions visibility;
  SiftOptions sift;
  MoveabilityOptions moveability;
  double association_distance = 0.05;  // metres between box centres
  // The share of a track's voxels a cluster must hold to continue it (association.h); 0
  // matches by geometry alone.
  double association_min_shared = 0.3;
  double min_object_size = 0.02;  // metres: thinner boxes are deepened away from the camera
  // Metres, footprint diagonal: a larger cluster is not an object (a map smeared by a pose
  // error), and is left out. Large things that stand on a support (a board, a crate) are
  // objects: they hide what is behind them, and the robot learns it cannot take them.
  double max_object_diagonal = 1.5;
  double fusion_crop_margin = 0.05;  // metres around the workspace bounds that are fused
  // The optional semantic detector (yolo_detector.h): with a model and the target's class, an
  // object's detection score is the mean of its SIFT score and the best score of a detection
  // of that class whose box holds the centre of the object's crop.
  YoloOptions semantic;      // semantic.model_path empty: no semantic detector
  std::string target_class;  // must be one of semantic.class_names when a model is set

  absl::Status Validate() const;
};

struct StageTimings {
  double registration_ms = 0, fusion_ms = 0, segmentation_ms = 0, boxes_ms = 0, association_ms = 0,
         detection_ms = 0, moveability_ms = 0, total_ms = 0;
};

struct PerceivedObject {
  world::MeasuredObject measurement;  // track_id, box, octants, scores
  DetectionScore detection;
  double semantic = -1.0;  // the semantic detector's score, -1 without one
  MoveabilityResult moveability;
  int points = 0;  // in the fused cluster
};

struct PipelineResult {
  RegistrationResult registration;
  Eigen::Isometry3d camera_to_map = Eigen::Isometry3d::Identity();
  std::vector<PerceivedObject> objects;
  // Tracks this frame ended as parts of others (association.h): the session's objects of those
  // tracks are gone, what they were is in the other's.
  std::vector<Tracker::Merge> merged;
  int clusters = 0;  // in the fused map, visible or not
  std::size_t map_voxels = 0;
  bool map_saturated = false;
  StageTimings timings;

  std::vector<world::MeasuredObject> Measurements() const;
};

class Pipeline {
 public:
  // `targets`: the target's reference images (may be empty: no detector). INVALID_ARGUMENT for
  // bad options or unusable target images.
  static absl::StatusOr<std::unique_ptr<Pipeline>> Create(const world::Workspace& workspace,
                                                          const PipelineOptions& options,
                                                          const std::vector<Image>& targets);
  ~Pipeline();

  // See the file comment. INVALID_ARGUMENT (or RESOURCE_EXHAUSTED for a cloud beyond the
  // limit) leaves the pipeline's state untouched.
  absl::StatusOr<PipelineResult> Process(const Frame& frame);

  // The robot took away the object of track `track_id` (a successful removal): the track ends,
  // so that whatever stood behind or inside its box is a new object with a new id, and the
  // object's voxels leave the fused map, its unseen back included. Live tracks whose centre
  // lies in that box, or whose box holds its centre, end too (perception had seen them as
  // parts of the object before they merged into it, or this track as a part of theirs). The next
  // frame then shows what is there now. Returns the ended track ids, `track_id` first; NOT_FOUND
  // for an id that is not a live track (nothing changes).
  absl::StatusOr<std::vector<std::uint64_t>> ObjectRemoved(std::uint64_t track_id);

  // What Process checks before it changes anything: the same error, or OK.
  absl::Status Check(const Frame& frame) const;

  // The state that persists between frames (tracks, visited poses, the fused map, the fused
  // objects registration falls back on) as bytes, and back into a pipeline created with the
  // same workspace and options: a restored pipeline processes the next frame as the saved one
  // would. SaveState(sink) hands the same bytes to `sink` in pieces of ~64 KiB (the fused map
  // is most of them: a sensor session's checkpoint held two copies of it before compressing).
  std::string SaveState() const;
  void SaveState(const std::function<void(std::string_view)>& sink) const;
  absl::Status RestoreState(std::string_view bytes);

  const VoxelMap& map() const;
  const Tracker& tracker() const;

 private:
  struct Impl;
  explicit Pipeline(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferret::perception
