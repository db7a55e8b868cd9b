#include "server/convert/belief_convert.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "server/convert/geometry_convert.h"

namespace ferret::server {
namespace {

namespace os = planner::object_search;

std::string PackFloats(const std::vector<float>& values) {
  std::string bytes(values.size() * sizeof(float), '\0');
  std::memcpy(bytes.data(), values.data(), bytes.size());
  return bytes;
}

}  // namespace

v1::Belief ToProto(const os::SearchSession& session) {
  v1::Belief b;
  const os::GridWorld& g = session.grid();
  v1::GridWorld* grid = b.mutable_grid();
  grid->set_rows(static_cast<std::uint32_t>(g.rows()));
  grid->set_cols(static_cast<std::uint32_t>(g.cols()));
  grid->set_resolution(g.resolution());
  grid->mutable_origin()->set_x(g.origin().x());
  grid->mutable_origin()->set_y(g.origin().y());
  const std::vector<float> level_p = g.Probabilities();
  grid->set_probabilities(PackFloats(g.CellProbabilities(level_p)));
  // Per cell the largest of its levels' log-odds, and each distinct support height's own.
  const std::size_t cells = static_cast<std::size_t>(g.rows()) * g.cols();
  std::vector<float> best(cells, 0.0f);
  std::vector<bool> any(cells, false);
  std::vector<float> heights;
  for (std::size_t i = 0; i < g.num_level_cells(); ++i) {
    int r = 0, c = 0;
    g.Locate(i, &r, &c);
    const std::size_t cell = static_cast<std::size_t>(r) * g.cols() + c;
    best[cell] = any[cell] ? std::max(best[cell], g.log_odds(i)) : g.log_odds(i);
    any[cell] = true;
    heights.push_back(g.height(i));
  }
  grid->set_log_odds(PackFloats(best));
  std::sort(heights.begin(), heights.end());
  heights.erase(std::unique(heights.begin(), heights.end()), heights.end());
  // One pass over the level cells fills every height's maps (GridWorld::CheckSize bounds
  // heights x cells).
  std::vector<std::vector<float>> level_maps(heights.size(), std::vector<float>(cells, 0.0f));
  std::vector<std::vector<float>> level_odds(heights.size(),
                                             std::vector<float>(cells, std::nanf("")));
  for (std::size_t i = 0; i < g.num_level_cells(); ++i) {
    const auto k = static_cast<std::size_t>(
        std::lower_bound(heights.begin(), heights.end(), g.height(i)) - heights.begin());
    int r = 0, c = 0;
    g.Locate(i, &r, &c);
    const std::size_t cell = static_cast<std::size_t>(r) * g.cols() + c;
    level_maps[k][cell] = level_p[i];
    level_odds[k][cell] = g.log_odds(i);
  }
  for (std::size_t k = 0; k < heights.size(); ++k) {
    v1::GridLevel* level = grid->add_levels();
    level->set_height(heights[k]);
    level->set_probabilities(PackFloats(level_maps[k]));
    level->set_log_odds(PackFloats(level_odds[k]));
  }
  const std::vector<double> p = session.TargetProbabilities();
  for (std::size_t i = 0; i < session.objects().size(); ++i) {
    const os::TrackedObject& o = session.objects()[i];
    v1::ObjectBelief* ob = b.add_objects();
    ob->set_object_id(o.id);
    ob->set_track_id(o.track_id);
    BoxToProto(o.box, ob->mutable_box());
    ob->set_target_probability(i < p.size() ? p[i] : 0.0);
    ob->set_moveability(o.BelievedMoveability(session.options().model.failed_removal_discount));
    ob->set_removed(o.removed);
    ob->set_times_seen(static_cast<std::uint32_t>(o.times_seen));
  }
  return b;
}

absl::StatusOr<std::string> RenderBeliefPng(const v1::Belief& belief, int scale) {
  const v1::GridWorld& g = belief.grid();
  const int rows = static_cast<int>(g.rows()), cols = static_cast<int>(g.cols());
  if (rows <= 0 || cols <= 0 ||
      g.probabilities().size() != static_cast<std::size_t>(rows) * cols * sizeof(float)) {
    return absl::InternalError("belief grid has no cells or its size disagrees with rows x cols");
  }
  scale = std::max(1, scale);
  std::vector<float> p(static_cast<std::size_t>(rows) * cols);
  std::memcpy(p.data(), g.probabilities().data(), g.probabilities().size());
  const float peak = std::max(*std::max_element(p.begin(), p.end()), 1e-12F);
  cv::Mat gray(rows, cols, CV_8UC1);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      // Row 0 of the image is the largest y.
      const float v = p[static_cast<std::size_t>(r) * cols + c] / peak;
      gray.at<std::uint8_t>(rows - 1 - r, c) =
          static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0F, 1.0F) * 255.0F));
    }
  }
  cv::Mat colour;
  cv::applyColorMap(gray, colour, cv::COLORMAP_INFERNO);
  if (scale > 1) cv::resize(colour, colour, {}, scale, scale, cv::INTER_NEAREST);

  double best = -1.0;
  int best_index = -1;
  for (int i = 0; i < belief.objects_size(); ++i) {
    if (!belief.objects(i).removed() && belief.objects(i).target_probability() > best) {
      best = belief.objects(i).target_probability();
      best_index = i;
    }
  }
  const double px = scale / g.resolution();
  for (int i = 0; i < belief.objects_size(); ++i) {
    const v1::ObjectBelief& o = belief.objects(i);
    if (o.removed()) continue;
    const v1::OrientedBox& b = o.box();
    const double cx = (b.center().x() - g.origin().x()) * px;
    const double cy = (rows * scale) - (b.center().y() - g.origin().y()) * px;
    const cv::RotatedRect rect(
        {static_cast<float>(cx), static_cast<float>(cy)},
        {static_cast<float>(b.extents().x() * px), static_cast<float>(b.extents().y() * px)},
        static_cast<float>(-b.yaw() * 180.0 / M_PI));
    cv::Point2f corners[4];
    rect.points(corners);
    std::vector<cv::Point> poly;
    for (const cv::Point2f& q : corners) poly.emplace_back(cvRound(q.x), cvRound(q.y));
    const cv::Scalar colour_line =
        i == best_index ? cv::Scalar(0, 255, 0) : cv::Scalar(255, 255, 255);
    cv::polylines(colour, poly, true, colour_line, std::max(1, scale / 4));
  }
  std::vector<std::uint8_t> png;
  try {
    if (!cv::imencode(".png", colour, png)) return absl::InternalError("PNG encoding failed");
  } catch (const cv::Exception& e) {
    return absl::InternalError(std::string("PNG encoding failed: ") + e.what());
  }
  return std::string(png.begin(), png.end());
}

}  // namespace ferret::server
