#include "perception/real_scene.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "perception/object_box.h"
#include "perception/pcd_io.h"

namespace ferret::perception {

std::vector<int> RealSceneResult::Pixels(const Cluster& c) const {
  std::vector<int> out;
  out.reserve(c.indices.size());
  for (int i : c.indices) out.push_back(pixel_of[static_cast<std::size_t>(i)]);
  return out;
}

world::Intrinsics FitIntrinsics(const PointCloud& cloud) {
  world::Intrinsics in;
  if (!cloud.organized()) return in;
  in.width = static_cast<int>(cloud.width);
  in.height = static_cast<int>(cloud.height);
  // u = fx * (x / z) + cx: two linear fits.
  Eigen::Matrix2d au = Eigen::Matrix2d::Zero(), av = Eigen::Matrix2d::Zero();
  Eigen::Vector2d bu = Eigen::Vector2d::Zero(), bv = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < cloud.points.size(); i += 7) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!p.allFinite() || p.z() == 0.0f) continue;
    const double u = static_cast<double>(i % cloud.width),
                 v = static_cast<double>(
                     i / cloud.width);  // NOLINT(bugprone-integer-division): the row
    const Eigen::Vector2d xu(p.x() / p.z(), 1.0), xv(p.y() / p.z(), 1.0);
    au += xu * xu.transpose();
    bu += xu * u;
    av += xv * xv.transpose();
    bv += xv * v;
  }
  const Eigen::Vector2d su = au.ldlt().solve(bu), sv = av.ldlt().solve(bv);
  in.fx = su.x();
  in.cx = su.y();
  in.fy = sv.x();
  in.cy = sv.y();
  return in;
}

RealSceneResult SegmentRealScene(const PointCloud& cloud, const SegmentationOptions& options,
                                 int min_points) {
  RealSceneResult r;
  if (!cloud.organized()) {
    r.status = absl::InvalidArgumentError("the real-scene segmentation needs an organized cloud");
    return r;
  }
  std::vector<Eigen::Vector3d> points;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    if (!cloud.points[i].allFinite()) continue;
    points.emplace_back(cloud.points[i].cast<double>());
    r.pixel_of.push_back(static_cast<int>(i));
  }
  if (points.empty()) {
    r.status = absl::InvalidArgumentError("the cloud has no valid point");
    return r;
  }
  auto clusters =
      SegmentOnDominantPlane(points, std::nullopt, Eigen::Vector3d::Zero(), options, &r.plane);
  if (!clusters.ok()) {
    r.status = clusters.status();
    return r;
  }
  const Eigen::Isometry3d to_plane = PlaneAlignedFrame(r.plane);
  for (Cluster& c : *clusters) {
    std::vector<Eigen::Vector3d> local;
    local.reserve(c.points.size());
    for (const auto& p : c.points) local.push_back(to_plane * p);
    const world::Box box = FitBox(local, 0.0);
    if (std::hypot(box.extents.x(), box.extents.y()) > options.max_object_size ||
        box.extents.z() > options.max_object_size ||
        static_cast<int>(c.points.size()) < min_points ||
        std::min(box.extents.x(), box.extents.y()) < 0.02 || box.extents.z() < 0.03) {
      continue;
    }
    r.boxes.push_back(box);
    r.clusters.push_back(std::move(c));
  }
  r.image = ColourImage(cloud);
  r.intrinsics = FitIntrinsics(cloud);
  return r;
}

namespace {

Eigen::Vector3d SortedExtents(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return Eigen::Vector3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e18), hi = Eigen::Vector3d::Constant(-1e18);
  for (const auto& p : points) {
    const Eigen::Vector3d q = eig.eigenvectors().transpose() * (p - mean);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  Eigen::Vector3d e = hi - lo;
  std::sort(e.data(), e.data() + 3);
  return e;
}

}  // namespace

int MatchClusterByShape(const RealSceneResult& scene, const PointCloud& model) {
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : model.points) {
    if (p.allFinite()) pts.emplace_back(p.cast<double>());
  }
  const Eigen::Vector3d target = SortedExtents(pts);
  int best = -1;
  double best_d = 1e18;
  for (std::size_t k = 0; k < scene.clusters.size(); ++k) {
    const double d = (SortedExtents(scene.clusters[k].points) - target).norm();
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(k);
    }
  }
  return best;
}

Image ClusterCrop(const RealSceneResult& scene, int k, double scale, double degrees) {
  Image out;
  if (k < 0 || k >= static_cast<int>(scene.clusters.size()) || scene.image.empty()) return out;
  const int w = scene.image.width;
  int u0 = w, v0 = scene.image.height, u1 = -1, v1 = -1;
  for (int p : scene.Pixels(scene.clusters[static_cast<std::size_t>(k)])) {
    u0 = std::min(u0, p % w);
    u1 = std::max(u1, p % w);
    v0 = std::min(v0, p / w);
    v1 = std::max(v1, p / w);
  }
  const cv::Mat image(scene.image.height, w, CV_8UC3,
                      const_cast<std::uint8_t*>(scene.image.bgr.data()));
  const cv::Mat crop = image(cv::Rect(u0, v0, u1 - u0 + 1, v1 - v0 + 1));
  const cv::Mat rot = cv::getRotationMatrix2D(
      cv::Point2f(static_cast<float>(crop.cols) / 2, static_cast<float>(crop.rows) / 2), degrees,
      scale);
  cv::Mat warped;
  cv::warpAffine(crop, warped, rot,
                 cv::Size(static_cast<int>(crop.cols * scale), static_cast<int>(crop.rows * scale)),
                 cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  out.width = warped.cols;
  out.height = warped.rows;
  out.bgr.assign(warped.data, warped.data + warped.total() * 3);
  return out;
}

Image ProjectToImage(const PointCloud& cloud, const world::Intrinsics& in,
                     const Image* colours_from) {
  cv::Mat canvas(in.height, in.width, CV_8UC3, cv::Scalar::all(0));
  cv::Mat filled(in.height, in.width, CV_8UC1, cv::Scalar::all(0));
  int u0 = in.width, v0 = in.height, u1 = -1, v1 = -1;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!p.allFinite() || p.z() == 0.0f) continue;
    const int u = static_cast<int>(std::lround(in.fx * p.x() / p.z() + in.cx));
    const int v = static_cast<int>(std::lround(in.fy * p.y() / p.z() + in.cy));
    if (u < 0 || v < 0 || u >= in.width || v >= in.height) continue;
    if (colours_from != nullptr && u < colours_from->width && v < colours_from->height) {
      const std::uint8_t* px =
          &colours_from->bgr[(static_cast<std::size_t>(v) * colours_from->width + u) * 3];
      canvas.at<cv::Vec3b>(v, u) = cv::Vec3b(px[0], px[1], px[2]);
    } else {
      const std::uint32_t c = cloud.rgb.empty() ? 0x808080u : cloud.rgb[i];
      canvas.at<cv::Vec3b>(v, u) =
          cv::Vec3b(static_cast<std::uint8_t>(c & 0xFF), static_cast<std::uint8_t>((c >> 8) & 0xFF),
                    static_cast<std::uint8_t>((c >> 16) & 0xFF));
    }
    filled.at<std::uint8_t>(v, u) = 255;
    u0 = std::min(u0, u);
    u1 = std::max(u1, u);
    v0 = std::min(v0, v);
    v1 = std::max(v1, v);
  }
  Image out;
  if (u1 < 0) return out;
  // Close pinholes between projected points with the neighbours' colours.
  cv::Mat closed;
  cv::dilate(canvas, closed, cv::Mat());
  closed.copyTo(canvas, ~filled);
  const cv::Mat crop = canvas(cv::Rect(u0, v0, u1 - u0 + 1, v1 - v0 + 1)).clone();
  out.width = crop.cols;
  out.height = crop.rows;
  out.bgr.assign(crop.data, crop.data + crop.total() * 3);
  return out;
}

}  // namespace ferret::perception
