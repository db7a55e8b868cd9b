#include "perception/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <optional>

#include <fmt/format.h>

#include "world/byte_codec.h"

namespace ferret::perception {

absl::Status PipelineOptions::Validate() const {
  if (absl::Status s = limits.Validate(); !s.ok()) return s;
  if (absl::Status s = registration.Validate(); !s.ok()) return s;
  if (absl::Status s = fusion.Validate(); !s.ok()) return s;
  if (absl::Status s = segmentation.Validate(); !s.ok()) return s;
  if (absl::Status s = sift.Validate(); !s.ok()) return s;
  if (absl::Status s = moveability.Validate(); !s.ok()) return s;
  if (!semantic.model_path.empty()) {
    if (absl::Status s = semantic.Validate(); !s.ok()) return s;
  }
  if (!(association_distance > 0) || !(min_object_size >= 0) || !(fusion_crop_margin >= 0) ||
      !(max_object_diagonal > 0) || !(association_min_shared >= 0 && association_min_shared <= 1)) {
    return absl::InvalidArgumentError(fmt::format(
        "PipelineOptions: association_distance = {} (> 0), min_object_size = {} (>= 0), "
        "fusion_crop_margin = {} (>= 0), max_object_diagonal = {} (> 0), "
        "association_min_shared = {} (in [0, 1])",
        association_distance, min_object_size, fusion_crop_margin, max_object_diagonal,
        association_min_shared));
  }
  return absl::OkStatus();
}

std::vector<world::MeasuredObject> PipelineResult::Measurements() const {
  std::vector<world::MeasuredObject> out;
  out.reserve(objects.size());
  for (const PerceivedObject& o : objects) out.push_back(o.measurement);
  return out;
}

namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

constexpr std::uint32_t kStateMagic = 0x50455246;  // "FREP"
// Version 2 adds each track's voxel sample, version 3 its parent; older versions are still
// read (no sample, no parent).
constexpr std::uint32_t kStateVersion = 4;

}  // namespace

struct Pipeline::Impl {
  world::Workspace workspace;
  PipelineOptions options;
  std::vector<world::Box> static_map;
  VoxelMap map;
  Tracker tracker;
  std::vector<Pose2D> visited;
  std::unique_ptr<SiftDetector> detector;
  std::unique_ptr<YoloDetector> semantic;
  int target_class_id = -1;
  // The fused objects after the last fused frame (downsampled), and their index.
  std::vector<Eigen::Vector3d> landmark_points;
  std::unique_ptr<Landmarks> landmarks;

  void SetLandmarks(std::vector<Eigen::Vector3d> points) {
    landmark_points = std::move(points);
    landmarks = landmark_points.empty() ? nullptr : std::make_unique<Landmarks>(landmark_points);
  }
  ReachModel reach;
  std::vector<double> lift_heights;

  Impl(const world::Workspace& w, const PipelineOptions& o)
      : workspace(w),
        options(o),
        map(o.fusion),
        tracker(o.association_distance, 1, o.association_min_shared) {}

  absl::Status Check(const Frame& frame) const;
  absl::StatusOr<PipelineResult> Process(const Frame& frame);
};

absl::Status Pipeline::Impl::Check(const Frame& frame) const {
  if (absl::Status s = frame.cloud.Validate(options.limits); !s.ok()) return s;
  if (!frame.cloud.organized()) {
    return absl::InvalidArgumentError(
        "the perception pipeline needs an organized cloud (width x height on the image grid)");
  }
  const world::Intrinsics& in = frame.intrinsics;
  if (!(in.fx > 0 && in.fy > 0 && std::isfinite(in.cx) && std::isfinite(in.cy))) {
    return absl::InvalidArgumentError(
        fmt::format("intrinsics fx = {}, fy = {} must be > 0 and cx, cy finite", in.fx, in.fy));
  }
  if (in.width != static_cast<int>(frame.cloud.width) ||
      in.height != static_cast<int>(frame.cloud.height)) {
    return absl::InvalidArgumentError(fmt::format("intrinsics are {}x{} but the cloud is {}x{}",
                                                  in.width, in.height, frame.cloud.width,
                                                  frame.cloud.height));
  }
  if (frame.image) {
    if (frame.image->width != static_cast<int>(frame.cloud.width) ||
        frame.image->height != static_cast<int>(frame.cloud.height)) {
      return absl::InvalidArgumentError(fmt::format(
          "image is {}x{} but the organized cloud is {}x{}: they must share the grid",
          frame.image->width, frame.image->height, frame.cloud.width, frame.cloud.height));
    }
    if (frame.image->bgr.size() !=
        static_cast<std::size_t>(frame.image->width) * frame.image->height * 3) {
      return absl::InvalidArgumentError("image holds the wrong number of bytes for its size");
    }
  }
  const Pose2D& b = frame.base_estimate;
  if (!std::isfinite(b.x) || !std::isfinite(b.y) || !std::isfinite(b.yaw) ||
      !frame.camera_in_base.matrix().allFinite()) {
    return absl::InvalidArgumentError("base pose and camera pose must be finite");
  }
  return absl::OkStatus();
}

absl::StatusOr<PipelineResult> Pipeline::Impl::Process(const Frame& frame) {
  if (absl::Status s = Check(frame); !s.ok()) return s;
  const Clock::time_point t0 = Clock::now();
  PipelineResult result;

  // 2. Scan matching.
  std::vector<Eigen::Vector3d> in_base;
  std::vector<std::uint32_t> colours;
  std::vector<Eigen::Vector3d> in_camera;
  in_base.reserve(frame.cloud.points.size());
  for (std::size_t i = 0; i < frame.cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = frame.cloud.points[i];
    if (!p.allFinite()) continue;
    in_base.push_back(frame.camera_in_base * p.cast<double>());
  }
  result.registration =
      RegisterToMap(Downsample(in_base, options.registration.voxel_size), static_map, true,
                    frame.base_estimate, options.registration, landmarks.get());
  result.camera_to_map = result.registration.pose.ToIsometry() * frame.camera_in_base;
  const world::Camera camera(result.camera_to_map, frame.intrinsics);
  const Clock::time_point t1 = Clock::now();

  // 3. Fusion: carve what this view sees through, then add its points in the workspace. A
  // frame that scan matching could not pin down is not fused (it would leave a displaced copy
  // of everything), unless the map is still empty.
  const bool fuse = result.registration.converged || map.size() == 0 || static_map.empty();
  if (fuse) map.Carve(camera, frame.cloud);
  const Eigen::Vector3d lo = workspace.bounds_min.array() - options.fusion_crop_margin;
  const Eigen::Vector3d hi = workspace.bounds_max.array() + options.fusion_crop_margin;
  std::vector<Eigen::Vector3d> in_map;
  const Eigen::Isometry3d base_to_map = result.registration.pose.ToIsometry();
  std::size_t k = 0;
  for (std::size_t i = 0; i < frame.cloud.points.size(); ++i) {
    if (!frame.cloud.points[i].allFinite()) continue;
    const Eigen::Vector3d p = base_to_map * in_base[k++];
    if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
    in_map.push_back(p);
    if (frame.image) {
      const std::uint8_t* px = &frame.image->bgr[i * 3];
      colours.push_back((static_cast<std::uint32_t>(px[2]) << 16) |
                        (static_cast<std::uint32_t>(px[1]) << 8) | px[0]);
    }
  }
  if (fuse) map.Insert(in_map, colours);
  result.map_voxels = map.size();
  result.map_saturated = map.saturated();
  const Clock::time_point t2 = Clock::now();

  // 4. Segmentation of the fused map; a frame that was not fused is segmented on its own (its
  // objects are where this frame, with the reported pose, sees them).
  const std::vector<Eigen::Vector3d> fused =
      fuse ? map.Points() : Downsample(in_map, options.fusion.voxel_size);
  auto clusters = SegmentObjects(fused, workspace, options.segmentation);
  if (!clusters.ok()) return clusters.status();
  result.clusters = static_cast<int>(clusters->size());
  if (fuse) {
    // The fused objects are the next frame's landmarks, should the furniture not suffice.
    std::vector<Eigen::Vector3d> object_points;
    for (const Cluster& c : *clusters) {
      object_points.insert(object_points.end(), c.points.begin(), c.points.end());
    }
    SetLandmarks(Downsample(object_points, 0.01));
  }
  const Clock::time_point t3 = Clock::now();

  // 5. Boxes.
  std::vector<world::Box> boxes;
  std::vector<const Cluster*> kept;
  for (const Cluster& c : *clusters) {
    world::Box box = FitBox(c.points, c.support_height);
    const double diagonal = std::hypot(box.extents.x(), box.extents.y());
    if (diagonal > options.max_object_diagonal) continue;
    // Only the near face of an object may have been seen: its depth is at least
    // min_object_size, the unseen part lying away from the camera.
    for (int a = 0; a < 2; ++a) {
      if (box.extents[a] >= options.min_object_size) continue;
      const Eigen::Vector3d axis = Eigen::AngleAxisd(box.yaw, Eigen::Vector3d::UnitZ()) *
                                   (a == 0 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY());
      const double away = axis.dot(box.center - camera.position()) >= 0 ? 1.0 : -1.0;
      box.center += away * axis * (options.min_object_size - box.extents[a]) / 2.0;
      box.extents[a] = options.min_object_size;
    }
    boxes.push_back(box);
    kept.push_back(&c);
  }
  const Clock::time_point t4 = Clock::now();

  // 6. Association, by the fused map's voxels where the frame was fused (a frame segmented
  // on its own holds voxels of its own pose, not the map's).
  std::vector<Observed> observed;
  observed.reserve(boxes.size());
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    Observed o{boxes[i], {}};
    if (fuse && options.association_min_shared > 0) {
      o.voxels.reserve(kept[i]->points.size());
      for (const Eigen::Vector3d& p : kept[i]->points) o.voxels.push_back(map.Key(p));
      std::sort(o.voxels.begin(), o.voxels.end());
      o.voxels.erase(std::unique(o.voxels.begin(), o.voxels.end()), o.voxels.end());
    }
    observed.push_back(std::move(o));
  }
  const std::vector<std::uint64_t> ids = tracker.Associate(observed);
  result.merged = tracker.merged();
  const Clock::time_point t5 = Clock::now();

  // 7. Visibility and detection (the semantic detector once per frame).
  visited.push_back(result.registration.pose);
  std::vector<SemanticDetection> semantic_hits;
  if (semantic && frame.image) {
    auto hits = semantic->Detect(*frame.image);
    if (!hits.ok()) return hits.status();
    for (const SemanticDetection& d : *hits) {
      if (d.class_id == target_class_id) semantic_hits.push_back(d);
    }
  }
  double detection_ms = 0, moveability_ms = 0;
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    std::vector<int> pixels;
    const std::uint32_t octants =
        VisibleOctants(boxes[i], kept[i]->points, camera, frame.cloud, options.visibility, &pixels);
    if (octants == 0) continue;
    PerceivedObject o;
    o.measurement.track_id = ids[i];
    o.measurement.box = boxes[i];
    o.measurement.visible_octants = octants;
    o.points = static_cast<int>(kept[i]->points.size());
    const Clock::time_point d0 = Clock::now();
    if (frame.image && detector && !pixels.empty()) {
      // The mask grows each point's pixel by about half the spacing of the fused map's voxels
      // there (1 pixel at 1.5 m, 3 within 0.5 m), enough to close it: more takes in the
      // background around a small object and hides its colours.
      double u = 0, v = 0, depth = 0;
      int pad = 3;
      if (camera.Project(boxes[i].center, &u, &v, &depth) && depth > 0) {
        pad = std::clamp(static_cast<int>(std::lround(options.fusion.voxel_size *
                                                      frame.intrinsics.fx / depth / 2.0)),
                         1, 3);
      }
      auto score = ScorePixels(*detector, *frame.image, pixels, pad);
      if (score.ok()) o.detection = *score;
    }
    o.measurement.detection_probability = o.detection.score;
    if (semantic && frame.image && !pixels.empty()) {
      double cu = 0, cv = 0;
      for (int p : pixels) {
        cu += p % frame.image->width;
        cv += static_cast<double>(p / frame.image->width);  // NOLINT(bugprone-integer-division)
      }
      cu /= static_cast<double>(pixels.size());
      cv /= static_cast<double>(pixels.size());
      o.semantic = 0.0;
      for (const SemanticDetection& d : semantic_hits) {
        if (cu >= d.x && cu <= d.x + d.w && cv >= d.y && cv <= d.y + d.h) {
          o.semantic = std::max(o.semantic, d.score);
        }
      }
      o.measurement.detection_probability = (o.detection.score + o.semantic) / 2.0;
    }
    const Clock::time_point d1 = Clock::now();
    o.moveability = EstimateMoveability(kept[i]->points, boxes[i], visited, lift_heights, reach,
                                        options.moveability);
    o.measurement.moveability = o.moveability.r_move;
    const Clock::time_point d2 = Clock::now();
    detection_ms += Ms(d0, d1);
    moveability_ms += Ms(d1, d2);
    result.objects.push_back(std::move(o));
  }
  // In track order: the session numbers new objects in the order they are measured.
  std::sort(result.objects.begin(), result.objects.end(),
            [](const PerceivedObject& a, const PerceivedObject& b) {
              return a.measurement.track_id < b.measurement.track_id;
            });
  const Clock::time_point t6 = Clock::now();
  result.timings.registration_ms = Ms(t0, t1);
  result.timings.fusion_ms = Ms(t1, t2);
  result.timings.segmentation_ms = Ms(t2, t3);
  result.timings.boxes_ms = Ms(t3, t4) + (Ms(t5, t6) - detection_ms - moveability_ms);
  result.timings.association_ms = Ms(t4, t5);
  result.timings.detection_ms = detection_ms;
  result.timings.moveability_ms = moveability_ms;
  result.timings.total_ms = Ms(t0, t6);
  return result;
}

Pipeline::Pipeline(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Pipeline::~Pipeline() = default;

absl::StatusOr<std::unique_ptr<Pipeline>> Pipeline::Create(const world::Workspace& workspace,
                                                           const PipelineOptions& options,
                                                           const std::vector<Image>& targets) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (absl::Status s = workspace.Validate(); !s.ok()) return s;
  auto impl = std::make_unique<Impl>(workspace, options);
  if (!options.semantic.model_path.empty()) {
    const auto& names = options.semantic.class_names;
    const auto it = std::find(names.begin(), names.end(), options.target_class);
    if (it == names.end()) {
      return absl::InvalidArgumentError(
          fmt::format("target_class '{}' is not among the semantic model's {} class names",
                      options.target_class, names.size()));
    }
    auto yolo = YoloDetector::Create(options.semantic);
    if (!yolo.ok()) return yolo.status();
    impl->semantic = std::move(*yolo);
    impl->target_class_id = static_cast<int>(it - names.begin());
  }
  for (const world::Furniture& f : workspace.furniture) {
    for (const world::Box& b : f.OccluderBoxes()) impl->static_map.push_back(b);
  }
  if (!targets.empty()) {
    auto detector = SiftDetector::Create(targets, options.sift);
    if (!detector.ok()) return detector.status();
    impl->detector = std::move(*detector);
  }
  impl->reach = ReachModel::For(workspace.robot);
  for (const world::LiftLevel& l : workspace.lift_levels) impl->lift_heights.push_back(l.height);
  return std::unique_ptr<Pipeline>(new Pipeline(std::move(impl)));
}

absl::Status Pipeline::Check(const Frame& frame) const { return impl_->Check(frame); }

absl::StatusOr<PipelineResult> Pipeline::Process(const Frame& frame) {
  // The stages mutate the map and the tracks only after every check passed; an exception in
  // a library call is reported, never thrown across this edge.
  try {
    return impl_->Process(frame);
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("perception failed: {}", e.what()));
  }
}

absl::StatusOr<std::vector<std::uint64_t>> Pipeline::ObjectRemoved(std::uint64_t track_id) {
  const std::optional<world::Box> box = impl_->tracker.Retire(track_id);
  if (!box) {
    return absl::NotFoundError(fmt::format("track {} is not a live track", track_id));
  }
  std::vector<std::uint64_t> ended = {track_id};
  std::vector<std::uint64_t> inside;
  for (const Track& t : impl_->tracker.tracks()) {
    if (box->Contains(t.box.center) || t.box.Contains(box->center)) inside.push_back(t.id);
  }
  for (const std::uint64_t id : inside) {
    impl_->tracker.Retire(id);
    ended.push_back(id);
  }
  impl_->map.EraseInside(*box, impl_->options.fusion.voxel_size / 2.0);
  return ended;
}

std::string Pipeline::SaveState() const {
  std::string bytes;
  SaveState([&bytes](std::string_view piece) { bytes.append(piece); });
  return bytes;
}

void Pipeline::SaveState(const std::function<void(std::string_view)>& sink) const {
  world::ByteWriter w(sink);
  w.Put(kStateMagic);
  w.Put(kStateVersion);
  w.Put<std::uint64_t>(impl_->tracker.next_id());
  w.Put<std::uint64_t>(impl_->tracker.tracks().size());
  for (const Track& t : impl_->tracker.tracks()) {
    w.Put(t.id);
    w.Put(t.frames_seen);
    w.PutArray(t.box.center.data(), 3);
    w.Put(t.box.yaw);
    w.PutArray(t.box.extents.data(), 3);
    w.Put<std::uint64_t>(t.voxels.size());
    w.PutArray(t.voxels.data(), t.voxels.size());
    w.Put(t.parent);
  }
  w.Put<std::uint64_t>(impl_->visited.size());
  for (const Pose2D& p : impl_->visited) w.Put(p);
  // As PutBytes(map.Serialize()) writes it: the size, then the bytes.
  w.Put<std::uint64_t>(impl_->map.SerializedSize());
  impl_->map.Serialize(w);
  w.Put<std::uint64_t>(impl_->landmark_points.size());
  for (const Eigen::Vector3d& p : impl_->landmark_points) w.PutArray(p.data(), 3);
  w.Flush();
}

absl::Status Pipeline::RestoreState(std::string_view bytes) {
  world::ByteReader r(bytes);
  std::uint32_t magic = 0, version = 0;
  std::uint64_t next_id = 0, n = 0;
  if (!r.Get(&magic) || !r.Get(&version) || magic != kStateMagic || version < 1 ||
      version > kStateVersion) {
    return absl::InvalidArgumentError("not a perception state of this version");
  }
  if (!r.Get(&next_id) || !r.GetCount(&n, 64)) {
    return absl::InvalidArgumentError("perception state is truncated");
  }
  std::vector<Track> tracks(n);
  for (Track& t : tracks) {
    if (!r.Get(&t.id) || !r.Get(&t.frames_seen) || !r.GetArray(t.box.center.data(), 3) ||
        !r.Get(&t.box.yaw) || !r.GetArray(t.box.extents.data(), 3)) {
      return absl::InvalidArgumentError("perception state is truncated (tracks)");
    }
    std::uint64_t voxels = 0;
    if (version >= 2 &&
        (!r.GetCount(&voxels, sizeof(std::int64_t)) || voxels > Tracker::kVoxelSample)) {
      return absl::InvalidArgumentError("perception state is truncated (track voxels)");
    }
    t.voxels.resize(voxels);
    if (!r.GetArray(t.voxels.data(), voxels) || !std::is_sorted(t.voxels.begin(), t.voxels.end())) {
      return absl::InvalidArgumentError("perception state has a damaged track");
    }
    if (version >= 3 && !r.Get(&t.parent)) {
      return absl::InvalidArgumentError("perception state is truncated (track parent)");
    }
  }
  if (!r.GetCount(&n, sizeof(Pose2D))) {
    return absl::InvalidArgumentError("perception state is truncated (poses)");
  }
  std::vector<Pose2D> visited(n);
  if (!r.GetArray(visited.data(), n))
    return absl::InvalidArgumentError("perception state is truncated");
  std::uint64_t map_bytes = 0;
  if (!r.GetCount(&map_bytes, 1))
    return absl::InvalidArgumentError("perception state is truncated (map)");
  std::string map(map_bytes, '\0');
  if (!r.GetArray(map.data(), map_bytes)) {
    return absl::InvalidArgumentError("perception state is truncated (map)");
  }
  std::vector<Eigen::Vector3d> landmark_points;
  if (version >= 4) {
    if (!r.GetCount(&n, 3 * sizeof(double))) {
      return absl::InvalidArgumentError("perception state is truncated (landmarks)");
    }
    landmark_points.resize(n);
    for (Eigen::Vector3d& p : landmark_points) {
      if (!r.GetArray(p.data(), 3) || !p.allFinite()) {
        return absl::InvalidArgumentError("perception state has damaged landmarks");
      }
    }
  }
  if (!r.done()) return absl::InvalidArgumentError("perception state has trailing data");
  VoxelMap restored(impl_->options.fusion);
  if (absl::Status s = restored.Deserialize(map); !s.ok()) return s;
  impl_->map = std::move(restored);
  impl_->tracker.Restore(std::move(tracks), next_id);
  impl_->visited = std::move(visited);
  impl_->SetLandmarks(std::move(landmark_points));
  return absl::OkStatus();
}

const VoxelMap& Pipeline::map() const { return impl_->map; }
const Tracker& Pipeline::tracker() const { return impl_->tracker; }

}  // namespace ferret::perception
