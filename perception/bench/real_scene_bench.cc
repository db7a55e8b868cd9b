#include "perception/bench/real_scene_bench.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

#include "perception/image.h"
#include "perception/pcd_io.h"
#include "perception/real_scene.h"
#include "perception/sift_detector.h"

namespace ferret::perception {
namespace {

std::string FindFile(const std::string& dir, const std::string& name) {
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    if (it->path().filename() == name) return it->path().string();
  }
  return {};
}

}  // namespace

int RunRealSceneBench(const std::string& dir, nlohmann::json* out) {
  const std::string scene_path = FindFile(dir, "milk_cartoon_all_small_clorox.pcd");
  const std::string milk_path = FindFile(dir, "milk.pcd");
  if (scene_path.empty() || milk_path.empty()) {
    std::fprintf(stderr,
                 "ferret-perfbench: --real %s holds no milk_cartoon_all_small_clorox.pcd and "
                 "milk.pcd (python3-pcl's examples)\n",
                 dir.c_str());
    return 2;
  }
  auto scene = LoadPcd(scene_path);
  auto milk = LoadPcd(milk_path);
  if (!scene.ok() || !milk.ok()) {
    std::fprintf(stderr, "ferret-perfbench: %s\n",
                 std::string((scene.ok() ? milk.status() : scene.status()).message()).c_str());
    return 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  RealSceneResult r = SegmentRealScene(*scene, {});
  const double seg_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!r.status.ok()) {
    std::fprintf(stderr, "ferret-perfbench: %s\n", std::string(r.status.message()).c_str());
    return 1;
  }
  // The carton is the cluster shaped like the carton's own cloud; its image crop, scaled and
  // turned, is the reference image every cluster is scored against.
  const int carton = MatchClusterByShape(r, *milk);
  const Image target = ClusterCrop(r, carton, 0.8, 10.0);
  if (const char* dump = std::getenv("FERRET_PERFBENCH_DUMP")) {
    std::ofstream(std::string(dump) + "/milk_target.png", std::ios::binary) << EncodePng(target);
  }
  auto detector = SiftDetector::Create({target}, {});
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
    auto s = ScorePixels(**detector, r.image, r.Pixels(r.clusters[k]), 3);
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

}  // namespace ferret::perception
