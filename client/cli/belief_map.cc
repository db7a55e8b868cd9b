#include "client/cli/belief_map.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <fmt/format.h>

namespace ferret::client::cli {
namespace {

std::vector<float> Floats(const std::string& bytes) {
  std::vector<float> v(bytes.size() / sizeof(float));
  if (!v.empty()) std::memcpy(v.data(), bytes.data(), v.size() * sizeof(float));
  return v;
}

struct Corner {
  double x, y;
};

std::vector<Corner> Footprint(const v1::OrientedBox& b) {
  const double c = std::cos(b.yaw()), s = std::sin(b.yaw());
  const double hx = b.extents().x() / 2, hy = b.extents().y() / 2;
  std::vector<Corner> out;
  for (const auto& [u, v] : {std::pair{hx, hy}, {-hx, hy}, {-hx, -hy}, {hx, -hy}}) {
    out.push_back({b.center().x() + c * u - s * v, b.center().y() + s * u + c * v});
  }
  return out;
}

char ObjectLetter(int i) { return static_cast<char>(i < 26 ? 'a' + i : 'A' + (i - 26) % 26); }

}  // namespace

std::string BeliefMap(const v1::Belief& belief, const v1::Workspace& workspace,
                      const v1::Action& last_action, const BeliefMapOptions& options) {
  const bool colour = options.colour;
  const v1::GridWorld& g = belief.grid();
  const int rows = static_cast<int>(g.rows()), cols = static_cast<int>(g.cols());
  const std::vector<float> p = Floats(g.probabilities());
  if (rows == 0 || cols == 0 || !(g.resolution() > 0.0) ||
      p.size() != static_cast<std::size_t>(rows) * cols) {
    return "no grid world in this belief\n";
  }
  const double res = g.resolution();
  // The region: the grid, the bounds, the furniture, the base poses (as the picture).
  double x0 = g.origin().x(), y0 = g.origin().y(), x1 = x0 + cols * res, y1 = y0 + rows * res;
  auto include = [&](double x, double y) {
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  };
  if (workspace.has_bounds()) {
    include(workspace.bounds().min().x(), workspace.bounds().min().y());
    include(workspace.bounds().max().x(), workspace.bounds().max().y());
  }
  for (const v1::Furniture& f : workspace.furniture()) {
    for (const Corner& q : Footprint(f.box())) include(q.x, q.y);
  }
  for (const v1::BasePose& b : workspace.base_poses()) include(b.pose().x(), b.pose().y());
  x0 -= 0.05, y0 -= 0.05, x1 += 0.05, y1 += 0.05;
  // Characters: `w` metres wide, 2w tall.
  double w = (x1 - x0) / std::max(8, options.max_cols);
  if (options.max_rows > 0) w = std::max(w, (y1 - y0) / (2.0 * options.max_rows));
  const int out_cols = std::max(1, static_cast<int>(std::ceil((x1 - x0) / w)));
  const int out_rows = std::max(1, static_cast<int>(std::ceil((y1 - y0) / (2 * w))));
  auto column = [&](double x) { return static_cast<int>(std::floor((x - x0) / w)); };
  auto row = [&](double y) { return static_cast<int>(std::floor((y1 - y) / (2 * w))); };
  auto inside = [&](int r, int c) { return r >= 0 && r < out_rows && c >= 0 && c < out_cols; };

  // Heat: the mean P of the grid cells under 4 x 4 points of each character (a character may
  // be smaller or larger than a cell; either way no row or column of the map is skipped).
  std::vector<double> heat(static_cast<std::size_t>(out_rows) * out_cols, 0.0);
  std::vector<bool> on_grid(heat.size(), false);
  constexpr int kSamples = 4;
  for (int tr = 0; tr < out_rows; ++tr) {
    for (int tc = 0; tc < out_cols; ++tc) {
      double sum = 0.0;
      int hits = 0;
      for (int sy = 0; sy < kSamples; ++sy) {
        for (int sx = 0; sx < kSamples; ++sx) {
          const double x = x0 + (tc + (sx + 0.5) / kSamples) * w;
          const double y = y1 - (tr + (sy + 0.5) / kSamples) * 2 * w;
          const int c = static_cast<int>(std::floor((x - g.origin().x()) / res));
          const int r = static_cast<int>(std::floor((y - g.origin().y()) / res));
          if (r < 0 || r >= rows || c < 0 || c >= cols) continue;
          sum += p[static_cast<std::size_t>(r) * cols + c];
          ++hits;
        }
      }
      const std::size_t i = static_cast<std::size_t>(tr) * out_cols + tc;
      if (hits > 0) heat[i] = sum / hits, on_grid[i] = true;
    }
  }
  double peak = 1e-12;
  for (double v : heat) peak = std::max(peak, v);
  std::vector<char> glyph(heat.size(), ' ');
  static const char kRamp[] = " .:-=+*%";
  for (std::size_t i = 0; i < heat.size(); ++i) {
    if (on_grid[i]) glyph[i] = kRamp[std::lround(heat[i] / peak * 7.0)];
  }
  // Furniture outlines, sampled along their edges.
  for (const v1::Furniture& f : workspace.furniture()) {
    const std::vector<Corner> q = Footprint(f.box());
    for (std::size_t e = 0; e < 4; ++e) {
      const Corner a = q[e], b = q[(e + 1) % 4];
      const int steps = 4 * out_cols;
      for (int s = 0; s <= steps; ++s) {
        const double t = static_cast<double>(s) / steps;
        const int r = row(a.y + t * (b.y - a.y)), c = column(a.x + t * (b.x - a.x));
        if (inside(r, c)) glyph[static_cast<std::size_t>(r) * out_cols + c] = '#';
      }
    }
  }
  // Objects and base poses on top.
  for (int i = 0; i < belief.objects_size(); ++i) {
    const v1::OrientedBox& b = belief.objects(i).box();
    const int r = row(b.center().y()), c = column(b.center().x());
    if (inside(r, c)) glyph[static_cast<std::size_t>(r) * out_cols + c] = ObjectLetter(i);
  }
  for (int i = 0; i < workspace.base_poses_size(); ++i) {
    const v1::Pose2D& pose = workspace.base_poses(i).pose();
    const int r = row(pose.y()), c = column(pose.x());
    if (!inside(r, c)) continue;
    glyph[static_cast<std::size_t>(r) * out_cols + c] =
        static_cast<std::uint32_t>(i) == belief.base_pose_index()
            ? '@'
            : static_cast<char>(i < 10 ? '0' + i : '+');
  }

  std::string out;
  for (int r = 0; r < out_rows; ++r) {
    for (int c = 0; c < out_cols; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * out_cols + c;
      const char ch = glyph[i];
      const bool heat_only = on_grid[i] && std::strchr(kRamp, ch) != nullptr;
      if (colour && heat_only) {
        // The 24-step grey ramp of the 256-colour palette, black to white.
        out += fmt::format("\033[48;5;{}m \033[0m", 232 + std::lround(heat[i] / peak * 23));
      } else {
        out += ch;
      }
    }
    while (!out.empty() && out.back() == ' ') out.pop_back();
    out += '\n';
  }
  out += fmt::format(
      "x {:.2f} .. {:.2f} m left to right, y {:.2f} .. {:.2f} m bottom to top; one character "
      "{:.0f} x {:.0f} mm; grid {} x {} cells of {:.0f} mm, P(target) per cell {} (peak "
      "{:.4f})\n",
      x0, x1, y0, y1, w * 1000, 2 * w * 1000, cols, rows, res * 1000,
      colour ? "dark to light" : "' .:-=+*%' low to high", peak);
  const bool declared = last_action.has_declare_target();
  const std::uint64_t declared_id = declared ? last_action.declare_target().object_id() : 0;
  int best = -1;
  for (int i = 0; i < belief.objects_size(); ++i) {
    const v1::ObjectBelief& o = belief.objects(i);
    if (!o.removed() &&
        (best < 0 || o.target_probability() > belief.objects(best).target_probability())) {
      best = i;
    }
  }
  const std::string pose_name =
      belief.base_pose_index() < static_cast<std::uint32_t>(workspace.base_poses_size())
          ? workspace.base_poses(static_cast<int>(belief.base_pose_index())).name()
          : "";
  out += fmt::format("robot: @ at base pose {} {}; digits: the other base poses; '#' furniture\n",
                     belief.base_pose_index(), pose_name);
  // With several support levels (a shelf), the share of the guess on each.
  if (g.levels_size() > 1) {
    out += "guess by support level:";
    for (const v1::GridLevel& level : g.levels()) {
      double mass = 0.0;
      for (float v : Floats(level.probabilities())) mass += v;
      out += fmt::format("  {:.2f} m {:.0f} %", level.height(), mass * 100);
    }
    out += "\n";
  }
  if (options.compact) {
    std::string line = "objects:";
    for (int i = 0; i < belief.objects_size(); ++i) {
      const v1::ObjectBelief& o = belief.objects(i);
      std::string item = fmt::format(
          " {} #{} {}", ObjectLetter(i), o.object_id(),
          o.removed() ? std::string("removed") : fmt::format("{:.2f}", o.target_probability()));
      if (i == best) item += " (most likely)";
      if (declared && o.object_id() == declared_id) item += " (DECLARED)";
      if (line.size() + item.size() > 100) out += line + "\n", line = "        ";
      line += item;
    }
    return out + line + "\n";
  }
  out += fmt::format("{:>3} {:>6} {:>9} {:>8} {:>6}  {}\n", "", "OBJECT", "P(TARGET)", "R_MOVE",
                     "SEEN", "CENTRE");
  for (int i = 0; i < belief.objects_size(); ++i) {
    const v1::ObjectBelief& o = belief.objects(i);
    std::string note = o.removed() ? "  removed" : "";
    if (i == best) note += "  most likely";
    if (declared && o.object_id() == declared_id) note += "  DECLARED";
    out += fmt::format("{:>3} {:>6} {:>9.3f} {:>8.2f} {:>6}  ({:.2f}, {:.2f}, {:.2f}){}\n",
                       ObjectLetter(i), o.object_id(), o.target_probability(), o.moveability(),
                       o.times_seen(), o.box().center().x(), o.box().center().y(),
                       o.box().center().z(), note);
  }
  return out;
}

}  // namespace ferret::client::cli
