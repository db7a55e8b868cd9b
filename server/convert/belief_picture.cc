#include "server/convert/belief_picture.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace ferret::server {
namespace {

// Colours (BGR).
const cv::Scalar kBackground(255, 255, 255);
const cv::Scalar kInk(30, 30, 30);
const cv::Scalar kNoSurface(222, 204, 186);  // blue-grey: no surface at this level
const cv::Scalar kFurniture(90, 90, 90);
const cv::Scalar kObject(255, 255, 255);
const cv::Scalar kBest(0, 210, 0);
const cv::Scalar kDeclared(255, 230, 0);
const cv::Scalar kRemoved(150, 150, 150);
const cv::Scalar kPose(140, 70, 0);
const cv::Scalar kCurrentPose(0, 0, 220);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kMarginLeft = 56, kMarginTop = 64, kMarginBottom = 44, kGap = 14, kBarWidth = 112;

// Map metres -> pixels of one panel.
struct View {
  double x0 = 0, y0 = 0, x1 = 1, y1 = 1;  // the map region shown
  double ppm = 100;                       // pixels per metre
  int left = 0, top = 0;                  // the panel's corner on the canvas
  int width() const { return static_cast<int>(std::lround((x1 - x0) * ppm)); }
  int height() const { return static_cast<int>(std::lround((y1 - y0) * ppm)); }
  cv::Point2f At(double x, double y) const {
    return {static_cast<float>(left + (x - x0) * ppm), static_cast<float>(top + (y1 - y) * ppm)};
  }
};

std::vector<float> Floats(const std::string& bytes) {
  std::vector<float> v(bytes.size() / sizeof(float));
  if (!v.empty()) std::memcpy(v.data(), bytes.data(), v.size() * sizeof(float));
  return v;
}

std::array<cv::Point2f, 4> Footprint(const v1::OrientedBox& b) {
  const double c = std::cos(b.yaw()), s = std::sin(b.yaw());
  const double hx = b.extents().x() / 2, hy = b.extents().y() / 2;
  std::array<cv::Point2f, 4> out;
  const std::array<std::array<double, 2>, 4> corners = {
      {{hx, hy}, {-hx, hy}, {-hx, -hy}, {hx, -hy}}};
  for (std::size_t i = 0; i < 4; ++i) {
    out[i] = {static_cast<float>(b.center().x() + c * corners[i][0] - s * corners[i][1]),
              static_cast<float>(b.center().y() + s * corners[i][0] + c * corners[i][1])};
  }
  return out;
}

std::vector<cv::Point> Polygon(const View& v, const std::array<cv::Point2f, 4>& corners) {
  std::vector<cv::Point> out;
  for (const cv::Point2f& q : corners) {
    const cv::Point2f p = v.At(q.x, q.y);
    out.emplace_back(cvRound(p.x), cvRound(p.y));
  }
  return out;
}

// Text with a dark outline, readable on any cell colour.
void Label(cv::Mat& img, const std::string& text, cv::Point at, const cv::Scalar& colour,
           double size = 0.42) {
  cv::putText(img, text, at, kFont, size, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, text, at, kFont, size, colour, 1, cv::LINE_AA);
}

void Text(cv::Mat& img, const std::string& text, cv::Point at, double size = 0.42,
          const cv::Scalar& colour = kInk) {
  cv::putText(img, text, at, kFont, size, colour, 1, cv::LINE_AA);
}

// A round tick spacing giving about six ticks over `range` metres.
double TickStep(double range) {
  for (double step : {0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0}) {
    if (range / step <= 7.0) return step;
  }
  return 10.0;
}

std::string TickLabel(double value, double step) {
  if (std::abs(value) < 1e-9) value = 0.0;  // no "-0.0"
  const bool tenths = std::abs(step * 10.0 - std::round(step * 10.0)) < 1e-9;
  return tenths ? fmt::format("{:.1f}", value) : fmt::format("{:.2f}", value);
}

void Axes(cv::Mat& img, const View& v) {
  cv::rectangle(img, {v.left, v.top}, {v.left + v.width(), v.top + v.height()}, kInk, 1);
  const double xs = TickStep(v.x1 - v.x0), ys = TickStep(v.y1 - v.y0);
  for (double t = std::ceil(v.x0 / xs - 1e-9) * xs; t <= v.x1 + 1e-9; t += xs) {
    const int px = cvRound(v.At(t, v.y0).x), bottom = v.top + v.height();
    cv::line(img, {px, bottom}, {px, bottom + 5}, kInk, 1);
    Text(img, TickLabel(t, xs), {px - 12, bottom + 19});
  }
  for (double t = std::ceil(v.y0 / ys - 1e-9) * ys; t <= v.y1 + 1e-9; t += ys) {
    const int py = cvRound(v.At(v.x0, t).y);
    cv::line(img, {v.left - 5, py}, {v.left, py}, kInk, 1);
    Text(img, TickLabel(t, ys), {v.left - 42, py + 4});
  }
  Text(img, "x (m)", {v.left + v.width() / 2 - 16, v.top + v.height() + 38});
  Text(img, "y (m)", {v.left - 50, v.top - 6});
}

struct Panel {
  std::string title;
  double height = std::numeric_limits<double>::quiet_NaN();  // a level's; NaN: all levels
  std::vector<float> p;                                      // per cell
  std::vector<float> log_odds;  // per cell, NaN where there is no surface; empty: unknown
};

}  // namespace

absl::StatusOr<std::string> RenderBeliefPicture(const v1::Belief& belief,
                                                const v1::Workspace& workspace,
                                                const v1::Action& last_action, int scale) {
  const v1::GridWorld& g = belief.grid();
  const int rows = static_cast<int>(g.rows()), cols = static_cast<int>(g.cols());
  const std::size_t cells = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (rows <= 0 || cols <= 0 || !(g.resolution() > 0.0) ||
      g.probabilities().size() != cells * sizeof(float)) {
    return absl::InvalidArgumentError(
        "belief grid has no cells or its size disagrees with rows x cols");
  }

  // The map region: the grid, the workspace bounds, the furniture and every base pose.
  const double res = g.resolution();
  double x0 = g.origin().x(), y0 = g.origin().y();
  double x1 = x0 + cols * res, y1 = y0 + rows * res;
  auto include = [&](double x, double y) {
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  };
  if (workspace.has_bounds()) {
    include(workspace.bounds().min().x(), workspace.bounds().min().y());
    include(workspace.bounds().max().x(), workspace.bounds().max().y());
  }
  for (const v1::Furniture& f : workspace.furniture()) {
    for (const cv::Point2f& q : Footprint(f.box())) include(q.x, q.y);
  }
  for (const v1::BasePose& b : workspace.base_poses()) include(b.pose().x(), b.pose().y());
  const double margin = 0.12;
  x0 -= margin, y0 -= margin, x1 += margin, y1 += margin;
  const double span = std::max(x1 - x0, y1 - y0);
  View view;
  view.x0 = x0, view.y0 = y0, view.x1 = x1, view.y1 = y1;
  view.ppm = std::clamp(std::max(1, scale) / res, 480.0 / span, 1400.0 / span);

  std::vector<Panel> panels;
  panels.push_back(
      {"all levels", std::numeric_limits<double>::quiet_NaN(), Floats(g.probabilities()), {}});
  if (g.levels_size() > 1) {
    for (const v1::GridLevel& level : g.levels()) {
      Panel p{"", level.height(), Floats(level.probabilities()), Floats(level.log_odds())};
      if (p.p.size() != cells) continue;
      if (p.log_odds.size() != cells) p.log_odds.clear();
      double mass = 0.0;
      for (float v : p.p) mass += v;
      p.title =
          fmt::format("level z = {:.2f} m: {:.0f} % of the guess", level.height(), 100.0 * mass);
      panels.push_back(std::move(p));
    }
  }
  float peak = 1e-12F;
  for (const Panel& p : panels) {
    for (float v : p.p) {
      if (std::isfinite(v)) peak = std::max(peak, v);
    }
  }
  // The colour map as a lookup table.
  cv::Mat ramp(256, 1, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<std::uint8_t>(i) = static_cast<std::uint8_t>(i);
  cv::Mat lut;
  cv::applyColorMap(ramp, lut, cv::COLORMAP_INFERNO);
  auto colour_of = [&](float v) {
    const int i = static_cast<int>(std::lround(std::clamp(v / peak, 0.0F, 1.0F) * 255.0F));
    const cv::Vec3b c = lut.at<cv::Vec3b>(i);
    return cv::Scalar(c[0], c[1], c[2]);
  };

  const int pw = view.width(), ph = view.height();
  const int n = static_cast<int>(panels.size());
  const int width = n * (kMarginLeft + pw + kGap) + kBarWidth;
  const int height = kMarginTop + ph + kMarginBottom;
  cv::Mat img(height, width, CV_8UC3, kBackground);

  // The most likely object and the declared one.
  int best = -1;
  for (int i = 0; i < belief.objects_size(); ++i) {
    const v1::ObjectBelief& o = belief.objects(i);
    if (!o.removed() &&
        (best < 0 || o.target_probability() > belief.objects(best).target_probability())) {
      best = i;
    }
  }
  const bool declared = last_action.has_declare_target();
  const std::uint64_t declared_id = declared ? last_action.declare_target().object_id() : 0;

  for (int k = 0; k < n; ++k) {
    const Panel& panel = panels[static_cast<std::size_t>(k)];
    view.left = kMarginLeft + k * (kMarginLeft + pw + kGap);
    view.top = kMarginTop;
    // Cells.
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const std::size_t i = static_cast<std::size_t>(r) * cols + c;
        const bool no_surface = !panel.log_odds.empty() && std::isnan(panel.log_odds[i]);
        const cv::Point2f a = view.At(g.origin().x() + c * res, g.origin().y() + (r + 1) * res);
        const cv::Point2f b = view.At(g.origin().x() + (c + 1) * res, g.origin().y() + r * res);
        cv::rectangle(img, cv::Point(cvRound(a.x), cvRound(a.y)),
                      cv::Point(cvRound(b.x) - 1, cvRound(b.y) - 1),
                      no_surface ? kNoSurface : colour_of(panel.p[i]), cv::FILLED);
      }
    }
    const cv::Point2f ga = view.At(g.origin().x(), g.origin().y() + rows * res);
    const cv::Point2f gb = view.At(g.origin().x() + cols * res, g.origin().y());
    cv::rectangle(img, ga, gb, kInk, 1);
    // Furniture.
    for (const v1::Furniture& f : workspace.furniture()) {
      const std::vector<cv::Point> poly = Polygon(view, Footprint(f.box()));
      cv::polylines(img, poly, true, kFurniture, 2, cv::LINE_AA);
      Text(img, f.name(), {poly[2].x + 3, poly[2].y - 4}, 0.38, kFurniture);
    }
    // Objects, the most likely and the declared one last (on top).
    std::vector<int> order;
    for (int i = 0; i < belief.objects_size(); ++i) {
      if (i != best && belief.objects(i).object_id() != declared_id) order.push_back(i);
    }
    if (best >= 0 && belief.objects(best).object_id() != declared_id) order.push_back(best);
    for (int i = 0; i < belief.objects_size(); ++i) {
      if (declared && belief.objects(i).object_id() == declared_id) order.push_back(i);
    }
    for (int i : order) {
      const v1::ObjectBelief& o = belief.objects(i);
      // A level's panel shows the objects standing on it.
      const double bottom = o.box().center().z() - o.box().extents().z() / 2;
      if (!std::isnan(panel.height) && std::abs(bottom - panel.height) > 0.05) continue;
      const bool is_declared = declared && o.object_id() == declared_id;
      const cv::Scalar colour = is_declared   ? kDeclared
                                : o.removed() ? kRemoved
                                : i == best   ? kBest
                                              : kObject;
      const std::vector<cv::Point> poly = Polygon(view, Footprint(o.box()));
      cv::polylines(img, poly, true, colour, is_declared ? 3 : (i == best ? 2 : 1), cv::LINE_AA);
      int top = poly[0].y, right = poly[0].x;
      for (const cv::Point& q : poly) top = std::min(top, q.y), right = std::max(right, q.x);
      const std::string text =
          o.removed() ? fmt::format("#{} removed", o.object_id())
                      : fmt::format("#{} {:.2f}", o.object_id(), o.target_probability());
      Label(img, text, {right + 2, top + 2}, colour, 0.38);
    }
    // Base poses: numbered, the last observation's filled with its heading.
    for (int i = 0; i < workspace.base_poses_size(); ++i) {
      const v1::Pose2D& pose = workspace.base_poses(i).pose();
      const cv::Point2f at = view.At(pose.x(), pose.y());
      const bool current = static_cast<std::uint32_t>(i) == belief.base_pose_index();
      const cv::Scalar colour = current ? kCurrentPose : kPose;
      const cv::Point2f tip =
          view.At(pose.x() + 0.16 * std::cos(pose.yaw()), pose.y() + 0.16 * std::sin(pose.yaw()));
      cv::arrowedLine(img, at, tip, colour, current ? 2 : 1, cv::LINE_AA, 0, 0.35);
      cv::circle(img, at, 8, colour, current ? cv::FILLED : 1, cv::LINE_AA);
      Text(img, std::to_string(i), {cvRound(at.x) - 4, cvRound(at.y) + 4}, 0.36,
           current ? cv::Scalar(255, 255, 255) : colour);
    }
    Axes(img, view);
    Text(img, panel.title, {view.left + 4, view.top - 10}, 0.45);
  }

  // Colour bar, shared by the panels.
  const int bar_left = n * (kMarginLeft + pw + kGap) + 8, bar_w = 16;
  for (int y = 0; y < ph; ++y) {
    const float v = peak * static_cast<float>(ph - 1 - y) / static_cast<float>(std::max(1, ph - 1));
    cv::line(img, {bar_left, kMarginTop + y}, {bar_left + bar_w, kMarginTop + y}, colour_of(v));
  }
  cv::rectangle(img, {bar_left, kMarginTop}, {bar_left + bar_w, kMarginTop + ph}, kInk, 1);
  for (int t = 0; t <= 4; ++t) {
    const int y = kMarginTop + ph - t * ph / 4;
    cv::line(img, {bar_left + bar_w, y}, {bar_left + bar_w + 4, y}, kInk, 1);
    Text(img, fmt::format("{:.2g}", peak * t / 4.0), {bar_left + bar_w + 6, y + 4}, 0.36);
  }
  Text(img, "P(target)", {bar_left, kMarginTop - 24}, 0.4);
  Text(img, "per cell", {bar_left, kMarginTop - 10}, 0.4);

  // Title: which step, the best object, the declaration.
  std::string title =
      fmt::format("after step {}: {} objects", belief.sequence(), belief.objects_size());
  if (best >= 0) {
    title += fmt::format(", most likely #{} (P {:.2f})", belief.objects(best).object_id(),
                         belief.objects(best).target_probability());
  }
  if (declared) title += fmt::format(", declared #{}", declared_id);
  title += fmt::format("; robot at base pose {}; {:.0f} mm cells", belief.base_pose_index(),
                       res * 1000.0);
  Text(img, title, {8, 22}, 0.5);

  std::vector<std::uint8_t> png;
  try {
    if (!cv::imencode(".png", img, png)) return absl::InternalError("PNG encoding failed");
  } catch (const cv::Exception& e) {
    return absl::InternalError(std::string("PNG encoding failed: ") + e.what());
  }
  return std::string(png.begin(), png.end());
}

}  // namespace ferret::server
