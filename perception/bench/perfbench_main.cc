// ferret-perfbench: the perception pipeline's latency and accuracy on rendered frames of the
// scene suite (and, with --real DIR, on the real milk scene from python3-pcl's examples).
//
// For each scene, one pipeline sees the frames of every robot configuration in turn (the
// fused map grows as on a robot looking around); each frame is rendered from the true base pose
// with depth noise, while the reported base pose carries an injected error (5 cm in a random
// direction, 5 degrees of random sign by default: --pose-error-m, --pose-error-deg) that scan
// matching must remove. ferret-bench's simulated robot reports its true pose, so
// `--pose-error-m 0 --pose-error-deg 0` shows perception as the task-success figures meet it.
#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "perception/bench/real_scene_bench.h"
#include "perception/object_box.h"
#include "perception/pipeline.h"
#include "perception/segmentation.h"
#include "perception/sift_detector.h"
#include "sim/render/scene_renderer.h"
#include "sim/scene_yaml.h"

namespace {

namespace pc = ferret::perception;
namespace sim = ferret::sim;
namespace world = ferret::world;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// ROC AUC by the Mann-Whitney statistic (ties count one half).
double Auc(const std::vector<double>& positives, const std::vector<double>& negatives) {
  if (positives.empty() || negatives.empty()) return std::nan("");
  double wins = 0;
  for (double p : positives) {
    for (double n : negatives) wins += p > n ? 1.0 : (p == n ? 0.5 : 0.0);
  }
  return wins / (static_cast<double>(positives.size()) * static_cast<double>(negatives.size()));
}

double QuarterWrap(double a) {  // yaw difference of boxes, modulo a quarter turn
  const double q = std::numbers::pi / 2;
  a = std::fmod(a, q);
  if (a > q / 2) a -= q;
  if (a < -q / 2) a += q;
  return std::abs(a);
}

constexpr int kFractionBins = 4;
// Lower edges of the visible-pixel bins of the detection-by-size figures.
constexpr std::array<int, 6> kPixelBins{0, 150, 300, 600, 1200, 2400};

int PixelBin(int pixels) {
  int bin = 0;
  while (bin + 1 < static_cast<int>(kPixelBins.size()) &&
         pixels >= kPixelBins[static_cast<std::size_t>(bin + 1)]) {
    ++bin;
  }
  return bin;
}

struct Figures {
  int frames = 0;
  std::vector<double> total, registration, fusion, segmentation, boxes, detection, moveability,
      render;
  int expected = 0, recalled = 0;
  std::vector<double> center_error, yaw_error_deg, reg_error_m, reg_error_deg;
  std::vector<double> target_scores, other_scores;
  int registration_converged = 0;
  // Frames showing at least half of the target, and how perception did on it there: one
  // object with the target's box (centre within 3 cm, each extent within max(2 cm, 25 %)),
  // that object scored >= 0.5; otherwise lost inside another object's box (merged) or missed.
  int target_frames = 0, target_alone = 0, target_detected = 0, target_merged = 0,
      target_missed = 0;
  int max_tracks = 0;      // the most tracks the pipeline held (duplicates show here)
  int tracks_created = 0;  // over the scene's frames: what a session would number
  // The detector as the planner's model sees it: frames where the target shows a visible
  // fraction in [k/4, (k+1)/4) of its unoccluded area (the last bin up to 1), how often it was
  // measured as an object there, and how often that object scored >= 0.5 (the session's hit).
  std::array<int, kFractionBins> fraction_frames{}, fraction_measured{}, fraction_hits{};
  // ... and how many octants perception reported visible there (a histogram over 0..8).
  std::array<std::array<int, world::kOctants + 1>, kFractionBins> fraction_octants{};
  std::vector<double> full_view_scores;  // the target's where >= 3/4 of it shows
  // The detector by apparent size: views showing >= 3/4 of an object, binned by its visible
  // pixels (kPixelBins): the target's frames, measured and hit (scored >= 0.5), and the
  // distractors' measured views and hits.
  std::array<int, kPixelBins.size()> pixel_frames{}, pixel_measured{}, pixel_hits{},
      pixel_other_measured{}, pixel_other_hits{};
  int scene_objects = 0;
};

// Whether `box` is `truth` as one object (the Figures comment).
bool SameBox(const world::Box& box, const world::Box& truth) {
  if ((box.center - truth.center).norm() > 0.03) return false;
  // The footprint's sides in either order (a square or round one may be fitted turned).
  const double a0 = std::min(box.extents.x(), box.extents.y());
  const double a1 = std::max(box.extents.x(), box.extents.y());
  const double b0 = std::min(truth.extents.x(), truth.extents.y());
  const double b1 = std::max(truth.extents.x(), truth.extents.y());
  auto close = [](double a, double b) { return std::abs(a - b) <= std::max(0.02, 0.25 * b); };
  return close(a0, b0) && close(a1, b1) && close(box.extents.z(), truth.extents.z());
}

// A track this frame started, with the nearest track that lived before it: the trace of why
// association did not keep an object's track.
void TraceNewTracks(const std::string& scene, const world::Configuration& c,
                    const std::vector<pc::Track>& before, const std::vector<pc::Track>& after) {
  for (const pc::Track& t : after) {
    const bool old = std::any_of(before.begin(), before.end(),
                                 [&t](const pc::Track& b) { return b.id == t.id; });
    if (old) continue;
    const pc::Track* near = nullptr;
    double best = 1e9;
    for (const pc::Track& b : before) {
      const double d = (b.box.center - t.box.center).head<2>().norm();
      if (d < best) {
        best = d;
        near = &b;
      }
    }
    const world::Box& n = t.box;
    std::fprintf(stderr, "%s c%d%d%d new track %llu at (%.3f, %.3f, %.3f) %.3f x %.3f x %.3f",
                 scene.c_str(), c.base, c.head, c.lift, static_cast<unsigned long long>(t.id),
                 n.center.x(), n.center.y(), n.center.z(), n.extents.x(), n.extents.y(),
                 n.extents.z());
    if (near != nullptr) {
      const world::Box& b = near->box;
      std::fprintf(stderr, "; nearest track %llu at %.3f m: (%.3f, %.3f, %.3f) %.3f x %.3f x %.3f",
                   static_cast<unsigned long long>(near->id), best, b.center.x(), b.center.y(),
                   b.center.z(), b.extents.x(), b.extents.y(), b.extents.z());
    }
    std::fprintf(stderr, "\n");
  }
}

// The error injected into each frame's reported base pose.
struct PoseError {
  double metres = 0.05;  // in a random direction
  double degrees = 5.0;  // of random sign
};

int RunScene(const std::string& path, int max_frames, std::uint64_t seed,
             const std::vector<std::string>& without, const PoseError& error,
             const pc::PipelineOptions& options, Figures* f) {
  auto scene = sim::LoadSceneFile(path);
  if (!scene.ok()) {
    std::fprintf(stderr, "ferret-perfbench: %s\n", std::string(scene.status().message()).c_str());
    return 2;
  }
  auto renderer = sim::SceneRenderer::Create(*scene, {});
  if (!renderer.ok()) {
    std::fprintf(stderr, "ferret-perfbench: %s\n",
                 std::string(renderer.status().message()).c_str());
    return 2;
  }
  auto pipeline =
      pc::Pipeline::Create(scene->workspace, options, (*renderer)->TargetImages(4, 0.45));
  if (!pipeline.ok()) {
    std::fprintf(stderr, "ferret-perfbench: %s\n",
                 std::string(pipeline.status().message()).c_str());
    return 1;
  }
  // FERRET_PERFBENCH_TRACE; for the trace only, the detector scoring the target's rendered
  // pixels.
  const bool tracing = std::getenv("FERRET_PERFBENCH_TRACE") != nullptr;
  absl::StatusOr<std::unique_ptr<pc::SiftDetector>> oracle =
      absl::FailedPreconditionError("not tracing");
  if (tracing) oracle = pc::SiftDetector::Create((*renderer)->TargetImages(4, 0.45), {});
  ferret::world::Rng rng(seed);
  const world::Workspace& w = scene->workspace;
  const int target = scene->TargetIndex();
  std::vector<bool> present(scene->objects.size(), true);
  for (std::size_t i = 0; i < present.size(); ++i) {
    present[i] = std::find(without.begin(), without.end(), scene->objects[i].name) == without.end();
  }
  f->scene_objects += static_cast<int>(std::count(present.begin(), present.end(), true));
  int frames = 0;
  for (int b = 0; b < static_cast<int>(w.base_poses.size()); ++b) {
    for (int h = 0; h < static_cast<int>(w.head_presets.size()); ++h) {
      for (int l = 0; l < static_cast<int>(w.lift_levels.size()); ++l) {
        if (frames++ >= max_frames) return 0;
        const world::Configuration c{b, h, l};
        const world::Camera camera = w.CameraAt(c);
        const world::BasePose& bp = w.base_poses[static_cast<std::size_t>(b)];
        const pc::Pose2D truth{bp.x, bp.y, bp.yaw};
        const auto r0 = std::chrono::steady_clock::now();
        sim::RenderedFrame rendered = (*renderer)->Render(camera, present, &rng);
        f->render.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - r0)
                .count());
        const double dir = 2 * std::numbers::pi * rng.Uniform01();
        pc::Frame frame;
        frame.cloud = std::move(rendered.cloud);
        frame.image = std::move(rendered.image);
        frame.intrinsics = w.robot.camera;
        frame.camera_in_base = truth.ToIsometry().inverse() * camera.camera_to_map();
        frame.base_estimate = {
            truth.x + error.metres * std::cos(dir), truth.y + error.metres * std::sin(dir),
            truth.yaw + (rng.Bernoulli(0.5) ? 1 : -1) * error.degrees * std::numbers::pi / 180};
        // The tracks before the frame, for the trace of the ones it starts (copied only then).
        const std::vector<pc::Track> tracks_before =
            tracing ? (*pipeline)->tracker().tracks() : std::vector<pc::Track>{};
        auto result = (*pipeline)->Process(frame);
        if (!result.ok()) {
          std::fprintf(stderr, "ferret-perfbench: %s frame %d: %s\n", scene->name.c_str(), frames,
                       std::string(result.status().message()).c_str());
          return 1;
        }
        ++f->frames;
        const pc::StageTimings& t = result->timings;
        f->total.push_back(t.total_ms);
        f->registration.push_back(t.registration_ms);
        f->fusion.push_back(t.fusion_ms);
        f->segmentation.push_back(t.fusion_ms + t.segmentation_ms + t.boxes_ms);
        f->boxes.push_back(t.boxes_ms);
        f->detection.push_back(t.detection_ms);
        f->moveability.push_back(t.moveability_ms);
        const pc::Pose2D& p = result->registration.pose;
        if (result->registration.converged) ++f->registration_converged;
        if (tracing) {
          std::fprintf(stderr,
                       "%s c%d%d%d registration %d lm %d %.0f ms info %.5f corr %d fit %.2f err "
                       "%.4f m %.3f deg\n",
                       scene->name.c_str(), b, h, l, result->registration.converged,
                       result->registration.used_landmarks, t.registration_ms,
                       result->registration.information, result->registration.correspondences,
                       result->registration.fitness, std::hypot(p.x - truth.x, p.y - truth.y),
                       (p.yaw - truth.yaw) * 57.3);
        }
        f->reg_error_m.push_back(std::hypot(p.x - truth.x, p.y - truth.y));
        f->reg_error_deg.push_back(
            std::abs(std::remainder(p.yaw - truth.yaw, 2 * std::numbers::pi)) * 180 /
            std::numbers::pi);
        // Ground truth: objects >= 4 cm showing at least 30 % of their area (their unoccluded
        // projection, also where it falls outside the image).
        const std::vector<int> alone = (*renderer)->UnoccludedPixels(camera, 320);
        f->max_tracks =
            std::max(f->max_tracks, static_cast<int>((*pipeline)->tracker().tracks().size()));
        f->tracks_created = static_cast<int>((*pipeline)->tracker().next_id() - 1);
        if (tracing) {
          TraceNewTracks(scene->name, c, tracks_before, (*pipeline)->tracker().tracks());
        }
        if (target >= 0 && present[static_cast<std::size_t>(target)]) {
          const sim::SceneObject& goal = scene->objects[static_cast<std::size_t>(target)];
          const int seen =
              static_cast<int>(std::count(rendered.labels.begin(), rendered.labels.end(), target));
          if (alone[static_cast<std::size_t>(target)] > 0 &&
              seen >= 0.5 * alone[static_cast<std::size_t>(target)]) {
            ++f->target_frames;
            const pc::PerceivedObject* hit = nullptr;
            bool merged = false;
            for (const pc::PerceivedObject& po : result->objects) {
              if (SameBox(po.measurement.box, goal.box)) hit = &po;
              if (po.measurement.box.FootprintContains(goal.box.center.x(), goal.box.center.y())) {
                merged = true;
                if (tracing && !SameBox(po.measurement.box, goal.box)) {
                  const Eigen::Vector3d& e = po.measurement.box.extents;
                  std::fprintf(stderr,
                               "%s c%d%d%d target merged into a box at (%.3f, %.3f, %.3f) of "
                               "%.3f x %.3f x %.3f, %d points\n",
                               scene->name.c_str(), b, h, l, po.measurement.box.center.x(),
                               po.measurement.box.center.y(), po.measurement.box.center.z(), e.x(),
                               e.y(), e.z(), po.points);
                }
              }
            }
            if (hit != nullptr) {
              ++f->target_alone;
              if (hit->measurement.detection_probability >= 0.5) ++f->target_detected;
            } else if (merged) {
              ++f->target_merged;
            } else {
              ++f->target_missed;
            }
          }
        }
        std::vector<bool> used(result->objects.size(), false);
        for (std::size_t i = 0; i < scene->objects.size(); ++i) {
          const sim::SceneObject& o = scene->objects[i];
          if (!present[i]) continue;
          const int seen = static_cast<int>(
              std::count(rendered.labels.begin(), rendered.labels.end(), static_cast<int>(i)));
          int best = -1;
          double best_d = 0.05;
          for (std::size_t k = 0; k < result->objects.size(); ++k) {
            const double d =
                (result->objects[k].measurement.box.center - o.box.center).head<2>().norm();
            if (!used[k] && d < best_d) {
              best_d = d;
              best = static_cast<int>(k);
            }
          }
          const bool expected = std::min(o.box.extents.x(), o.box.extents.y()) >= 0.04 &&
                                alone[i] > 0 && seen >= 0.3 * alone[i];
          if (tracing) {
            std::fprintf(
                stderr,
                "%s c%d%d%d %-8s seen %5d/%5d expected %d found %d (%zu objects, %d clusters)\n",
                scene->name.c_str(), b, h, l, o.name.c_str(), seen, alone[i], expected, best >= 0,
                result->objects.size(), result->clusters);
          }
          // The target's visible fraction bin, for the detection calibration.
          const int bin =
              alone[i] > 0
                  ? std::min(kFractionBins - 1,
                             static_cast<int>(kFractionBins * static_cast<double>(seen) / alone[i]))
                  : -1;
          const bool counted = static_cast<int>(i) == target && alone[i] > 0 && seen > 0;
          if (counted) ++f->fraction_frames[static_cast<std::size_t>(bin)];
          const bool full_view = alone[i] > 0 && bin == kFractionBins - 1;
          const auto pixel_bin = static_cast<std::size_t>(PixelBin(seen));
          if (full_view && static_cast<int>(i) == target) ++f->pixel_frames[pixel_bin];
          if (best < 0) {
            if (expected) ++f->expected;
            continue;
          }
          used[static_cast<std::size_t>(best)] = true;
          const pc::PerceivedObject& po = result->objects[static_cast<std::size_t>(best)];
          if (expected) {
            ++f->expected;
            ++f->recalled;
            f->center_error.push_back((po.measurement.box.center - o.box.center).norm());
            if (o.shape == sim::SceneObject::Shape::kBox) {
              f->yaw_error_deg.push_back(QuarterWrap(po.measurement.box.yaw - o.box.yaw) * 180 /
                                         std::numbers::pi);
            }
          }
          (static_cast<int>(i) == target ? f->target_scores : f->other_scores)
              .push_back(po.measurement.detection_probability);
          if (counted && tracing) {
            // The colour cue again on the renderer's own pixels of the target: what a perfect
            // mask would score, to tell a mask that takes in the background from a target that
            // looks unlike its reference images.
            std::vector<int> label_pixels;
            for (std::size_t q = 0; q < rendered.labels.size(); ++q) {
              if (rendered.labels[q] == target) label_pixels.push_back(static_cast<int>(q));
            }
            double label_d = 1.0;
            if (oracle.ok() && frame.image && !label_pixels.empty()) {
              if (auto os = pc::ScorePixels(**oracle, *frame.image, label_pixels, 0); os.ok()) {
                label_d = os->colour_distance;
              }
            }
            std::fprintf(stderr,
                         "%s c%d%d%d target visible %.2f octants %d score %.2f sift %.2f kp %d "
                         "matches %d inliers %d colour %.2f (d %.2f, %.2f on its own pixels) "
                         "points %d\n",
                         scene->name.c_str(), b, h, l, static_cast<double>(seen) / alone[i],
                         std::popcount(po.measurement.visible_octants), po.detection.score,
                         po.detection.sift, po.detection.keypoints, po.detection.matches,
                         po.detection.inliers, po.detection.colour, po.detection.colour_distance,
                         label_d, po.points);
          }
          if (counted && bin == kFractionBins - 1) {
            f->full_view_scores.push_back(po.measurement.detection_probability);
          }
          if (full_view) {
            const bool hit = po.measurement.detection_probability >= 0.5;
            if (static_cast<int>(i) == target) {
              ++f->pixel_measured[pixel_bin];
              f->pixel_hits[pixel_bin] += hit ? 1 : 0;
            } else {
              ++f->pixel_other_measured[pixel_bin];
              f->pixel_other_hits[pixel_bin] += hit ? 1 : 0;
            }
          }
          if (counted) {
            ++f->fraction_octants[static_cast<std::size_t>(bin)][static_cast<std::size_t>(
                std::popcount(po.measurement.visible_octants))];
            ++f->fraction_measured[static_cast<std::size_t>(bin)];
            if (po.measurement.detection_probability >= 0.5) {
              ++f->fraction_hits[static_cast<std::size_t>(bin)];
            }
          }
        }
      }
    }
  }
  return 0;
}

void Append(const std::vector<double>& from, std::vector<double>* to) {
  to->insert(to->end(), from.begin(), from.end());
}

// Adds one scene's figures to the pooled ones.
void Pool(const Figures& s, Figures* f) {
  f->frames += s.frames;
  for (const auto& [from, to] :
       {std::pair{&s.total, &f->total}, std::pair{&s.registration, &f->registration},
        std::pair{&s.fusion, &f->fusion}, std::pair{&s.segmentation, &f->segmentation},
        std::pair{&s.boxes, &f->boxes}, std::pair{&s.detection, &f->detection},
        std::pair{&s.moveability, &f->moveability}, std::pair{&s.render, &f->render},
        std::pair{&s.center_error, &f->center_error},
        std::pair{&s.yaw_error_deg, &f->yaw_error_deg}, std::pair{&s.reg_error_m, &f->reg_error_m},
        std::pair{&s.reg_error_deg, &f->reg_error_deg},
        std::pair{&s.target_scores, &f->target_scores},
        std::pair{&s.other_scores, &f->other_scores},
        std::pair{&s.full_view_scores, &f->full_view_scores}}) {
    Append(*from, to);
  }
  f->expected += s.expected;
  f->recalled += s.recalled;
  f->registration_converged += s.registration_converged;
  f->target_frames += s.target_frames;
  f->target_alone += s.target_alone;
  f->target_detected += s.target_detected;
  f->target_merged += s.target_merged;
  f->target_missed += s.target_missed;
  for (int k = 0; k < kFractionBins; ++k) {
    const auto u = static_cast<std::size_t>(k);
    f->fraction_frames[u] += s.fraction_frames[u];
    f->fraction_measured[u] += s.fraction_measured[u];
    f->fraction_hits[u] += s.fraction_hits[u];
    for (std::size_t o = 0; o <= world::kOctants; ++o) {
      f->fraction_octants[u][o] += s.fraction_octants[u][o];
    }
  }
  for (std::size_t k = 0; k < kPixelBins.size(); ++k) {
    f->pixel_frames[k] += s.pixel_frames[k];
    f->pixel_measured[k] += s.pixel_measured[k];
    f->pixel_hits[k] += s.pixel_hits[k];
    f->pixel_other_measured[k] += s.pixel_other_measured[k];
    f->pixel_other_hits[k] += s.pixel_other_hits[k];
  }
  f->max_tracks = std::max(f->max_tracks, s.max_tracks);
  f->tracks_created += s.tracks_created;
  f->scene_objects += s.scene_objects;
}

nlohmann::json Report(const Figures& f) {
  nlohmann::json j;
  j["frames"] = f.frames;
  j["median_total_ms"] = Quantile(f.total, 0.5);
  j["p90_total_ms"] = Quantile(f.total, 0.9);
  j["median_segmentation_ms"] = Quantile(f.segmentation, 0.5);
  j["p90_segmentation_ms"] = Quantile(f.segmentation, 0.9);
  for (const auto& [name, v] :
       {std::pair{"registration", &f.registration}, std::pair{"fusion", &f.fusion},
        std::pair{"boxes", &f.boxes}, std::pair{"detection", &f.detection},
        std::pair{"moveability", &f.moveability}, std::pair{"render", &f.render}}) {
    j[std::string("median_") + name + "_ms"] = Quantile(*v, 0.5);
    j[std::string("p90_") + name + "_ms"] = Quantile(*v, 0.9);
  }
  j["expected_objects"] = f.expected;
  j["object_recall"] = f.expected > 0 ? static_cast<double>(f.recalled) / f.expected : std::nan("");
  j["median_center_error_m"] = Quantile(f.center_error, 0.5);
  j["median_yaw_error_deg"] = Quantile(f.yaw_error_deg, 0.5);
  j["registration_error_m"] = Quantile(f.reg_error_m, 0.5);
  j["registration_error_deg"] = Quantile(f.reg_error_deg, 0.5);
  j["p90_registration_error_m"] = Quantile(f.reg_error_m, 0.9);
  j["registration_converged"] = f.registration_converged;
  j["detection_auc"] = Auc(f.target_scores, f.other_scores);
  j["target_views"] = f.target_scores.size();
  j["distractor_views"] = f.other_scores.size();
  j["target_half_visible_frames"] = f.target_frames;
  j["target_segmented_alone"] = f.target_alone;
  j["target_detected"] = f.target_detected;
  j["target_merged"] = f.target_merged;
  j["target_missed"] = f.target_missed;
  // The detection calibration: per visible-fraction bin, the share of frames in which the
  // target was measured, and of those, the share scored >= 0.5 (the true-positive rate the
  // planner's model assumes); the distractors' share >= 0.5 is its false-positive rate.
  nlohmann::json bins = nlohmann::json::array();
  for (int k = 0; k < kFractionBins; ++k) {
    const auto u = static_cast<std::size_t>(k);
    bins.push_back({{"visible_from", static_cast<double>(k) / kFractionBins},
                    {"frames", f.fraction_frames[u]},
                    {"measured", f.fraction_measured[u]},
                    {"hits", f.fraction_hits[u]},
                    {"octants", f.fraction_octants[u]}});
  }
  j["target_by_visible_fraction"] = bins;
  nlohmann::json by_pixels = nlohmann::json::array();
  for (std::size_t k = 0; k < kPixelBins.size(); ++k) {
    by_pixels.push_back({{"pixels_from", kPixelBins[k]},
                         {"target_frames", f.pixel_frames[k]},
                         {"target_measured", f.pixel_measured[k]},
                         {"target_hits", f.pixel_hits[k]},
                         {"distractor_measured", f.pixel_other_measured[k]},
                         {"distractor_hits", f.pixel_other_hits[k]}});
  }
  j["detection_by_visible_pixels"] = by_pixels;
  const auto fired = std::count_if(f.other_scores.begin(), f.other_scores.end(),
                                   [](double v) { return v >= 0.5; });
  j["distractor_hit_rate"] =
      f.other_scores.empty()
          ? std::nan("")
          : static_cast<double>(fired) / static_cast<double>(f.other_scores.size());
  // Where the session's hit threshold (0.5) sits: the share of full views of the target and of
  // distractor views scoring at least t.
  nlohmann::json sweep = nlohmann::json::array();
  for (double t = 0.30; t < 0.651; t += 0.05) {
    auto share = [t](const std::vector<double>& v) {
      return v.empty() ? std::nan("")
                       : static_cast<double>(
                             std::count_if(v.begin(), v.end(), [t](double x) { return x >= t; })) /
                             static_cast<double>(v.size());
    };
    sweep.push_back({{"threshold", t},
                     {"target_full_views", share(f.full_view_scores)},
                     {"distractors", share(f.other_scores)}});
  }
  j["threshold_sweep"] = sweep;
  j["max_tracks"] = f.max_tracks;
  j["tracks_created"] = f.tracks_created;
  j["scene_objects"] = f.scene_objects;
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ferret-perfbench: perception latency and accuracy on rendered and real frames"};
  bool quick = false, json = false;
  std::string real_dir;
  std::uint64_t seed = 1;
  // Default: every scene of the suite, in name order (each scene's seed is --seed plus its
  // position in the list).
  std::vector<std::string> scenes;
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(FERRET_SOURCE_DIR) + "/scenes")) {
    if (e.path().extension() == ".yaml") scenes.push_back(e.path().stem().string());
  }
  std::sort(scenes.begin(), scenes.end());
  app.add_flag("--quick", quick, "two scenes, six frames each (CI smoke run)");
  app.add_flag("--json", json, "print one JSON object instead of a table");
  app.add_option("--real", real_dir, "also run on the real milk scene found under this directory");
  app.add_option("--seed", seed, "noise and injected pose errors");
  app.add_option("--scenes", scenes,
                 "scene names in scenes/ or YAML paths (default: all of scenes/)");
  int frames = 1000;
  app.add_option("--frames", frames, "at most this many frames per scene (every configuration)");
  PoseError error;
  app.add_option("--pose-error-m", error.metres,
                 "metres of error in each frame's reported base pose (random direction)");
  app.add_option("--pose-error-deg", error.degrees,
                 "degrees of error in each frame's reported base yaw (random sign)");
  std::vector<std::string> without;
  app.add_option("--without", without,
                 "objects taken away before the frames (by name, in every scene that has them), "
                 "e.g. the occluders, so that the target shows");
  pc::PipelineOptions options;
  CLI11_PARSE(app, argc, argv);
  if (quick) scenes = {"table_4", "hidden_1"};
  Figures f;
  nlohmann::json per_scene = nlohmann::json::object();
  for (const std::string& s : scenes) {
    const std::string path = s.find('/') != std::string::npos || s.ends_with(".yaml")
                                 ? s
                                 : std::string(FERRET_SOURCE_DIR) + "/scenes/" + s + ".yaml";
    Figures one;
    if (int rc = RunScene(path, quick ? 6 : frames, seed++, without, error, options, &one); rc != 0)
      return rc;
    per_scene[std::filesystem::path(path).stem().string()] = Report(one);
    Pool(one, &f);
  }
  nlohmann::json report = Report(f);
  report["scenes"] = per_scene;
  if (!real_dir.empty()) {
    nlohmann::json real;
    if (int rc = pc::RunRealSceneBench(real_dir, &real); rc != 0) return rc;
    report["real"] = real;
  }
  if (json) {
    std::printf("%s\n", report.dump().c_str());
    return 0;
  }
  std::printf("ferret-perfbench: %d rendered frames of %zu scenes\n", f.frames, scenes.size());
  for (const auto& [k, v] : report.items()) {
    if (k == "real" || k == "scenes") continue;
    std::printf("  %-28s %s\n", k.c_str(), v.dump().c_str());
  }
  std::printf(
      "per scene (target: frames with half of it visible / one object with its box / "
      "scored >= 0.5 / merged into another / missed):\n");
  std::printf("  %-22s %7s %7s %6s %28s %18s\n", "scene", "recall", "auc", "frames",
              "target half/alone/det/mrg/miss", "tracks/made/objs");
  for (const auto& [name, s] : per_scene.items()) {
    std::printf("  %-22s %7.3f %7.3f %6d %8d/%4d/%4d/%4d/%4d %7d/%4d/%4d\n", name.c_str(),
                s["object_recall"].is_number() ? s["object_recall"].get<double>() : std::nan(""),
                s["detection_auc"].is_number() ? s["detection_auc"].get<double>() : std::nan(""),
                s["frames"].get<int>(), s["target_half_visible_frames"].get<int>(),
                s["target_segmented_alone"].get<int>(), s["target_detected"].get<int>(),
                s["target_merged"].get<int>(), s["target_missed"].get<int>(),
                s["max_tracks"].get<int>(), s["tracks_created"].get<int>(),
                s["scene_objects"].get<int>());
  }
  std::printf(
      "detection by the target's visible fraction (frames / measured as an object / scored >= "
      "0.5, pooled), distractors scored >= 0.5: %.3f\n",
      report["distractor_hit_rate"].is_number() ? report["distractor_hit_rate"].get<double>()
                                                : std::nan(""));
  for (const auto& b : report["target_by_visible_fraction"]) {
    const double from = b["visible_from"].get<double>();
    const int measured = b["measured"].get<int>();
    std::printf("  visible %.2f-%.2f  %5d / %5d / %5d  (hit rate %.2f), visible octants 0..8: %s\n",
                from, from + 1.0 / kFractionBins, b["frames"].get<int>(), measured,
                b["hits"].get<int>(),
                measured > 0 ? static_cast<double>(b["hits"].get<int>()) / measured : std::nan(""),
                b["octants"].dump().c_str());
  }
  std::printf(
      "detection by visible pixels, views showing >= 3/4 of the object (target frames / "
      "measured / hits; distractors measured / hits):\n");
  for (const auto& b : report["detection_by_visible_pixels"]) {
    const int tm = b["target_measured"].get<int>();
    const int dm = b["distractor_measured"].get<int>();
    std::printf("  pixels >= %5d  %5d / %5d / %5d (hit rate %.2f)  %6d / %5d (%.3f)\n",
                b["pixels_from"].get<int>(), b["target_frames"].get<int>(), tm,
                b["target_hits"].get<int>(),
                tm > 0 ? static_cast<double>(b["target_hits"].get<int>()) / tm : std::nan(""), dm,
                b["distractor_hits"].get<int>(),
                dm > 0 ? static_cast<double>(b["distractor_hits"].get<int>()) / dm : std::nan(""));
  }
  std::printf("share scoring >= t: full views of the target / distractor views\n");
  for (const auto& t : report["threshold_sweep"]) {
    std::printf(
        "  t %.2f  %.3f / %.4f\n", t["threshold"].get<double>(),
        t["target_full_views"].is_number() ? t["target_full_views"].get<double>() : std::nan(""),
        t["distractors"].is_number() ? t["distractors"].get<double>() : std::nan(""));
  }
  if (report.contains("real")) {
    std::printf("real milk scene:\n");
    for (const auto& [k, v] : report["real"].items()) {
      std::printf("  %-28s %s\n", k.c_str(), v.dump().c_str());
    }
  }
  return 0;
}
