// ferret-perfbench: the perception pipeline's latency and accuracy on rendered frames of the
// scene suite (and, with --real DIR, on the real milk scene from python3-pcl's examples).
//
// For each scene, one pipeline sees the frames of every robot configuration in turn (the
// fused map grows as on a robot looking around); each frame is rendered from the true base pose
// with depth noise, while the reported base pose carries an injected error (5 cm in a random
// direction, 5 degrees of random sign) that scan matching must remove.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "perception/object_box.h"
#include "perception/pcd_io.h"
#include "perception/pipeline.h"
#include "perception/real_scene.h"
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

struct Figures {
  int frames = 0;
  std::vector<double> total, registration, fusion, segmentation, boxes, detection, moveability,
      render;
  int expected = 0, recalled = 0;
  std::vector<double> center_error, yaw_error_deg, reg_error_m, reg_error_deg;
  std::vector<double> target_scores, other_scores;
  int registration_converged = 0;
};

int RunScene(const std::string& path, int max_frames, std::uint64_t seed, Figures* f) {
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
  auto pipeline = pc::Pipeline::Create(scene->workspace, {}, (*renderer)->TargetImages(4, 0.45));
  if (!pipeline.ok()) {
    std::fprintf(stderr, "ferret-perfbench: %s\n",
                 std::string(pipeline.status().message()).c_str());
    return 1;
  }
  ferret::world::Rng rng(seed);
  const world::Workspace& w = scene->workspace;
  const int target = scene->TargetIndex();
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
        sim::RenderedFrame rendered = (*renderer)->Render(camera, {}, &rng);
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
            truth.x + 0.05 * std::cos(dir), truth.y + 0.05 * std::sin(dir),
            truth.yaw + (rng.Bernoulli(0.5) ? 1 : -1) * 5.0 * std::numbers::pi / 180};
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
        if (std::getenv("FERRET_PERFBENCH_TRACE") != nullptr) {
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
        std::vector<bool> used(result->objects.size(), false);
        for (std::size_t i = 0; i < scene->objects.size(); ++i) {
          const sim::SceneObject& o = scene->objects[i];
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
          if (std::getenv("FERRET_PERFBENCH_TRACE") != nullptr) {
            std::fprintf(
                stderr,
                "%s c%d%d%d %-8s seen %5d/%5d expected %d found %d (%zu objects, %d clusters)\n",
                scene->name.c_str(), b, h, l, o.name.c_str(), seen, alone[i], expected, best >= 0,
                result->objects.size(), result->clusters);
          }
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
        }
      }
    }
  }
  return 0;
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
  return j;
}

std::string FindFile(const std::string& dir, const std::string& name) {
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    if (it->path().filename() == name) return it->path().string();
  }
  return {};
}

// The real milk scene: support plane, objects, and the carton found by its own image.
int RunReal(const std::string& dir, nlohmann::json* out) {
  const std::string scene_path = FindFile(dir, "milk_cartoon_all_small_clorox.pcd");
  const std::string milk_path = FindFile(dir, "milk.pcd");
  if (scene_path.empty() || milk_path.empty()) {
    std::fprintf(stderr,
                 "ferret-perfbench: --real %s holds no milk_cartoon_all_small_clorox.pcd and "
                 "milk.pcd (python3-pcl's examples)\n",
                 dir.c_str());
    return 2;
  }
  auto scene = pc::LoadPcd(scene_path);
  auto milk = pc::LoadPcd(milk_path);
  if (!scene.ok() || !milk.ok()) {
    std::fprintf(stderr, "ferret-perfbench: %s\n",
                 std::string((scene.ok() ? milk.status() : scene.status()).message()).c_str());
    return 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  pc::RealSceneResult r = pc::SegmentRealScene(*scene, {});
  const double seg_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!r.status.ok()) {
    std::fprintf(stderr, "ferret-perfbench: %s\n", std::string(r.status.message()).c_str());
    return 1;
  }
  // The carton is the cluster shaped like the carton's own cloud; its image crop, scaled and
  // turned, is the reference image every cluster is scored against.
  const int carton = pc::MatchClusterByShape(r, *milk);
  const pc::Image target = pc::ClusterCrop(r, carton, 0.8, 10.0);
  if (const char* dump = std::getenv("FERRET_PERFBENCH_DUMP")) {
    std::ofstream(std::string(dump) + "/milk_target.png", std::ios::binary)
        << pc::EncodePng(target);
  }
  auto detector = pc::SiftDetector::Create({target}, {});
  if (!detector.ok()) {
    std::fprintf(stderr, "ferret-perfbench: carton image: %s\n",
                 std::string(detector.status().message()).c_str());
    return 1;
  }
  double best = -1;
  int best_cluster = -1;
  std::vector<double> scores;
  const auto d0 = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < r.clusters.size(); ++k) {
    auto s = pc::ScorePixels(**detector, r.image, r.Pixels(r.clusters[k]), 3);
    scores.push_back(s.ok() ? s->score : 0.0);
    if (scores.back() > best) {
      best = scores.back();
      best_cluster = static_cast<int>(k);
    }
  }
  const double det_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - d0).count();
  nlohmann::json j;
  j["frames"] = 1;
  j["points"] = scene->CountValid();
  j["segmentation_ms"] = seg_ms;
  j["detection_ms"] = det_ms;
  j["total_ms"] = seg_ms + det_ms;
  j["plane_inliers"] = r.plane.inliers;
  j["objects"] = r.clusters.size();
  nlohmann::json boxes = nlohmann::json::array();
  for (const auto& b : r.boxes) boxes.push_back({b.extents.x(), b.extents.y(), b.extents.z()});
  j["box_extents_m"] = boxes;
  j["detection_scores"] = scores;
  j["carton_cluster"] = carton;
  j["carton_wins"] = carton >= 0 && carton == best_cluster;
  *out = j;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ferret-perfbench: perception latency and accuracy on rendered and real frames"};
  bool quick = false, json = false;
  std::string real_dir;
  std::uint64_t seed = 1;
  std::vector<std::string> scenes = {"table_2",  "table_4",  "table_6", "table_8",
                                     "table_10", "hidden_1", "hidden_2"};
  app.add_flag("--quick", quick, "two scenes, six frames each (CI smoke run)");
  app.add_flag("--json", json, "print one JSON object instead of a table");
  app.add_option("--real", real_dir, "also run on the real milk scene found under this directory");
  app.add_option("--seed", seed, "noise and injected pose errors");
  app.add_option("--scenes", scenes, "scene names in scenes/ or YAML paths");
  CLI11_PARSE(app, argc, argv);
  if (quick) scenes = {"table_4", "hidden_1"};
  Figures f;
  for (const std::string& s : scenes) {
    const std::string path = s.find('/') != std::string::npos || s.ends_with(".yaml")
                                 ? s
                                 : std::string(FERRET_SOURCE_DIR) + "/scenes/" + s + ".yaml";
    if (int rc = RunScene(path, quick ? 6 : 1000, seed++, &f); rc != 0) return rc;
  }
  nlohmann::json report = Report(f);
  if (!real_dir.empty()) {
    nlohmann::json real;
    if (int rc = RunReal(real_dir, &real); rc != 0) return rc;
    report["real"] = real;
  }
  if (json) {
    std::printf("%s\n", report.dump().c_str());
    return 0;
  }
  std::printf("ferret-perfbench: %d rendered frames of %zu scenes\n", f.frames, scenes.size());
  for (const auto& [k, v] : report.items()) {
    if (k == "real") continue;
    std::printf("  %-28s %s\n", k.c_str(), v.dump().c_str());
  }
  if (report.contains("real")) {
    std::printf("real milk scene:\n");
    for (const auto& [k, v] : report["real"].items()) {
      std::printf("  %-28s %s\n", k.c_str(), v.dump().c_str());
    }
  }
  return 0;
}
