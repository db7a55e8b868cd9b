#include "server/convert/belief_convert.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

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
  b.set_base_pose_index(static_cast<std::uint32_t>(session.configuration().base));
  // What the planner holds, all search threads together.
  const os::SearchSession::Planner& planner = session.planner();
  v1::BeliefStats* stats = b.mutable_stats();
  stats->set_particles(static_cast<std::uint32_t>(planner.belief().size()));
  for (int t = 0; t < planner.threads(); ++t) {
    const planner::SearchTree& tree = planner.tree(t);
    stats->set_tree_nodes(stats->tree_nodes() + tree.num_nodes());
    stats->set_tree_bytes(stats->tree_bytes() + tree.MemoryBytes() +
                          planner.trajectories(t).MemoryBytes());
    stats->set_stored_histories(stats->stored_histories() + planner.trajectories(t).size());
    if (tree.root() != planner::kNoNode) {
      stats->set_root_visits(stats->root_visits() + tree.v(tree.root()).visits);
    }
  }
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

}  // namespace ferret::server
