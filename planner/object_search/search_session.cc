#include "planner/object_search/search_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

namespace ferret::planner::object_search {

std::string_view ToString(PlannerKind k) {
  switch (k) {
    case PlannerKind::kGpomcp:
      return "gpomcp";
    case PlannerKind::kGpomcpUcb1:
      return "gpomcp_ucb1";
    case PlannerKind::kPomcpF:
      return "pomcp_f";
    case PlannerKind::kPomcp:
      return "pomcp";
  }
  return "unknown";
}

bool ParsePlannerKind(std::string_view text, PlannerKind* out) {
  for (PlannerKind k : {PlannerKind::kGpomcp, PlannerKind::kGpomcpUcb1, PlannerKind::kPomcpF,
                        PlannerKind::kPomcp}) {
    if (text == ToString(k)) {
      *out = k;
      return true;
    }
  }
  return false;
}

PomcpOptions SessionOptions::DefaultPomcpOptions() {
  PomcpOptions o;
  o.exploration = -1.0;             // the session uses R_max (ModelOptions::reward_declare)
  o.belief_distance_weight = -1.0;  // = the exploration constant, for gpomcp
  o.max_depth = 50;
  o.rollout_max_depth = 50;
  o.particles = 500;
  o.max_particles_per_node = 500;
  o.rejection_attempts_per_particle = 0;  // the session weighs and resamples itself
  o.rollout_knowledge = Knowledge::kPreferred;
  o.node_budget = 2'000'000;
  return o;
}

absl::Status SessionOptions::Validate() const {
  if (absl::Status s = pomcp.Validate(); !s.ok()) return s;
  if (absl::Status s = model.Validate(); !s.ok()) return s;
  if (absl::Status s = grid.Validate(); !s.ok()) return s;
  if (grid.resolution >= std::min(model.target_size.x(), model.target_size.y())) {
    return absl::InvalidArgumentError(fmt::format(
        "GridWorldOptions::resolution = {}, must be below the target's smallest x/y size {} "
        "(appendix H: coarser grids lose the target)",
        grid.resolution, std::min(model.target_size.x(), model.target_size.y())));
  }
  if (!(association_distance > 0.0)) {
    return absl::InvalidArgumentError(fmt::format(
        "SessionOptions::association_distance = {}, must be > 0", association_distance));
  }
  if (max_steps < 1) {
    return absl::InvalidArgumentError(
        fmt::format("SessionOptions::max_steps = {}, must be >= 1", max_steps));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<SearchSession>> SearchSession::Create(
    const Workspace& workspace, const SessionOptions& options, std::uint64_t seed) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (absl::Status s = workspace.Validate(); !s.ok()) return s;
  std::unique_ptr<SearchSession> session(new SearchSession(workspace, options, seed));
  if (absl::Status s = session->RebuildModel(); !s.ok()) return s;
  return session;
}

SearchSession::SearchSession(const Workspace& workspace, const SessionOptions& options,
                             std::uint64_t seed)
    : workspace_(workspace), options_(options), rng_(seed), planner_seed_(rng_()) {
  const bool gpomcp =
      options_.planner == PlannerKind::kGpomcp || options_.planner == PlannerKind::kGpomcpUcb1;
  PomcpOptions& p = options_.pomcp;
  if (p.exploration < 0.0) p.exploration = options_.model.reward_declare;
  if (options_.planner == PlannerKind::kGpomcp) {
    if (p.belief_distance_weight < 0.0) p.belief_distance_weight = p.exploration;
  } else {
    p.belief_distance_weight = 0.0;
  }
  p.record_trajectories = gpomcp;
  p.record_states = false;  // histories are rebuilt with the model's ReplayStep
  options_.model.use_guess = options_.planner != PlannerKind::kPomcp;
  config_ = workspace_.initial;
  grid_ = std::make_unique<GridWorld>(workspace_, options_.grid, options_.model.target_size);
}

absl::Status SearchSession::RebuildModel() {
  std::vector<KnownObject> known;
  known.reserve(objects_.size());
  for (const TrackedObject& o : objects_) known.push_back({o.box, o.moveability});
  auto model = ObjectSearchModel::Create(workspace_, std::move(known), options_.model);
  if (!model.ok()) return model.status();
  auto next = std::make_unique<ObjectSearchModel>(*std::move(model));
  if (planner_ == nullptr) {
    planner_ = std::make_unique<Planner>(*next, options_.pomcp, planner_seed_);
  } else {
    planner_->ReplaceModel(*next);
  }
  model_ = std::move(next);
  return absl::OkStatus();
}

absl::Status SearchSession::CheckMeasurement(const Measurement& m) const {
  const Configuration& c = m.config;
  if (c.base < 0 || c.base >= static_cast<int>(workspace_.base_poses.size()) || c.head < 0 ||
      c.head >= static_cast<int>(workspace_.head_presets.size()) || c.lift < 0 ||
      c.lift >= static_cast<int>(workspace_.lift_levels.size())) {
    return absl::InvalidArgumentError(fmt::format(
        "measurement configuration (base {}, head {}, lift {}) is not one of the workspace's",
        c.base, c.head, c.lift));
  }
  for (std::size_t i = 0; i < m.objects.size(); ++i) {
    const MeasuredObject& o = m.objects[i];
    if (!o.box.center.allFinite() || !std::isfinite(o.box.yaw) || !o.box.extents.allFinite() ||
        (o.box.extents.array() <= 0.0).any()) {
      return absl::InvalidArgumentError(
          fmt::format("objects[{}]: box must be finite with extents > 0", i));
    }
    if (!(o.detection_probability >= 0.0 && o.detection_probability <= 1.0)) {
      return absl::InvalidArgumentError(fmt::format(
          "objects[{}].detection_probability = {}, must be in [0, 1]", i, o.detection_probability));
    }
    if (!(o.moveability >= 0.0 && o.moveability <= 1.0)) {
      return absl::InvalidArgumentError(
          fmt::format("objects[{}].moveability = {}, must be in [0, 1]", i, o.moveability));
    }
    if (o.visible_octants > 0xFFu) {
      return absl::InvalidArgumentError(fmt::format(
          "objects[{}].visible_octants = {:#x}, only the low 8 bits may be set", i,
          o.visible_octants));
    }
  }
  return absl::OkStatus();
}

std::vector<int> SearchSession::Associate(const Measurement& m, int* new_count) {
  std::vector<int> assoc(m.objects.size(), -1);
  std::vector<bool> taken(objects_.size(), false);
  // Track ids first, then the nearest free centre.
  for (std::size_t k = 0; k < m.objects.size(); ++k) {
    if (m.objects[k].track_id == 0) continue;
    for (std::size_t j = 0; j < objects_.size(); ++j) {
      if (!taken[j] && objects_[j].track_id == m.objects[k].track_id) {
        assoc[k] = static_cast<int>(j);
        taken[j] = true;
        break;
      }
    }
  }
  for (std::size_t k = 0; k < m.objects.size(); ++k) {
    if (assoc[k] >= 0) continue;
    double best = options_.association_distance;
    for (std::size_t j = 0; j < objects_.size(); ++j) {
      if (taken[j] || objects_[j].removed) continue;
      if (m.objects[k].track_id != 0 && objects_[j].track_id != 0) continue;  // other tracks
      const double d = (objects_[j].box.center - m.objects[k].box.center).norm();
      if (d < best) {
        best = d;
        assoc[k] = static_cast<int>(j);
      }
    }
    if (assoc[k] >= 0) taken[static_cast<std::size_t>(assoc[k])] = true;
  }
  *new_count = static_cast<int>(std::count(assoc.begin(), assoc.end(), -1));
  return assoc;
}

SearchState SearchSession::Representative() const {
  SearchState s;
  s.base = static_cast<std::int8_t>(config_.base);
  s.head = static_cast<std::int8_t>(config_.head);
  s.lift = static_cast<std::int8_t>(config_.lift);
  s.target = -1;  // no guessed object standing anywhere
  for (std::size_t j = 0; j < objects_.size(); ++j) {
    if (objects_[j].removed) s.removed |= 1u << j;
  }
  return s;
}

SearchObservation SearchSession::RealObservation(const ObjectSearchModel& model,
                                                 const SearchState& rep, const Measurement& m,
                                                 const std::vector<int>& assoc, int first,
                                                 int last) const {
  SearchObservation o;
  std::vector<int> measured(objects_.size(), -1);
  for (std::size_t k = 0; k < assoc.size(); ++k) {
    if (assoc[k] >= 0) measured[static_cast<std::size_t>(assoc[k])] = static_cast<int>(k);
  }
  for (int j = first; j < last; ++j) {
    const std::uint32_t mask = model.VisibleOctants(rep, j);
    if (mask == 0) continue;
    const int k = measured[static_cast<std::size_t>(j)];
    const bool detected =
        k >= 0 && m.objects[static_cast<std::size_t>(k)].detection_probability >= 0.5;
    o.Set(j, mask, detected);
  }
  return o;
}

void SearchSession::UpdateParticles(const SearchObservation& o, ActionOutcome outcome,
                                    SessionStep* st) {
  const ModelOptions& mo = options_.model;
  int index = 0;
  const ObjectSearchModel::Kind kind = model_->Decode(last_action_, &index);
  std::vector<SearchState> moved;
  std::vector<double> weights;
  moved.reserve(particles_.size());
  weights.reserve(particles_.size());
  double total = 0.0, total_sq = 0.0;
  for (const SearchState& p : particles_) {
    SearchState s = p;
    double w = 1.0;
    if (kind == ObjectSearchModel::Kind::kRemove && outcome != ActionOutcome::kNotExecuted) {
      const bool movable = (s.movable >> index) & 1u;
      if (movable != (outcome == ActionOutcome::kSucceeded)) w = 0.0;
      if (outcome == ActionOutcome::kSucceeded) s.removed |= 1u << index;
    }
    s.base = static_cast<std::int8_t>(config_.base);
    s.head = static_cast<std::int8_t>(config_.head);
    s.lift = static_cast<std::int8_t>(config_.lift);
    model_->ApplyObservation(s, o);
    for (int j = 0; j < model_->num_objects(); ++j) {
      if (o.Mask(j) == 0) continue;
      const bool target = s.target == j;
      const double p_det = target ? mo.detection_true_positive : mo.detection_false_positive;
      w *= o.Detected(j) ? p_det : 1.0 - p_det;
    }
    total += w;
    total_sq += w * w;
    moved.push_back(s);
    weights.push_back(w);
  }
  st->effective_particles = total_sq > 0 ? total * total / total_sq : 0.0;
  const auto n = static_cast<std::size_t>(options_.pomcp.particles);
  if (!(total > 0.0)) {
    // Nothing explains the observation: start again from what is known for sure (the shared
    // log-odds and removals) with fresh hidden variables, and say so.
    st->depleted = true;
    SearchState known = moved.empty() ? Representative() : moved.front();
    known.target = kGuess;
    particles_.assign(n, known);
    for (SearchState& s : particles_) {
      s.movable = 0;
      for (std::size_t j = 0; j < objects_.size(); ++j) {
        if (rng_.Bernoulli(objects_[j].moveability)) s.movable |= 1u << j;
      }
    }
    return;
  }
  // Systematic resampling.
  particles_.clear();
  particles_.reserve(n);
  const double step = total / static_cast<double>(n);
  double u = rng_.Uniform01() * step, acc = 0.0;
  std::size_t i = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double target = u + static_cast<double>(k) * step;
    while (i + 1 < moved.size() && acc + weights[i] < target) acc += weights[i++];
    particles_.push_back(moved[i]);
  }
}

void SearchSession::GrowParticles(std::vector<SearchState>& states, int first_new,
                                  const Measurement& m, const std::vector<int>& assoc,
                                  const std::vector<double>& target_prior, Rng& rng) const {
  const ModelOptions& mo = options_.model;
  const SearchState rep = Representative();
  const SearchObservation seen =
      RealObservation(*model_, rep, m, assoc, first_new, model_->num_objects());
  for (int j = first_new; j < model_->num_objects(); ++j) {
    // The posterior that new object j is the target, for a particle whose target was not
    // among the known objects: the grid world's mass under it, times the detection's
    // likelihood ratio.
    const double prior = target_prior[static_cast<std::size_t>(j - first_new)];
    const bool det = seen.Detected(j);
    const double l1 = det ? mo.detection_true_positive : 1.0 - mo.detection_true_positive;
    const double l0 = det ? mo.detection_false_positive : 1.0 - mo.detection_false_positive;
    const double q = prior * l1 / (prior * l1 + (1.0 - prior) * l0);
    const double r_move = objects_[static_cast<std::size_t>(j)].moveability;
    for (SearchState& s : states) {
      s.log_odds[static_cast<std::size_t>(j)].fill(0.0f);
      if (rng.Bernoulli(r_move)) s.movable |= 1u << j;
      if (s.target == kGuess && rng.Bernoulli(q)) s.target = static_cast<std::int8_t>(j);
    }
  }
  // The new objects' part of the real observation moves their log-odds.
  SearchObservation new_part;
  for (int j = first_new; j < model_->num_objects(); ++j) {
    if (seen.Mask(j) != 0) new_part.Set(j, seen.Mask(j), seen.Detected(j));
  }
  for (SearchState& s : states) model_->ApplyObservation(s, new_part);
}

std::vector<std::vector<SearchSession::Planner::Replay>> SearchSession::ExtendHistories(
    int first_new, const Measurement& m, const std::vector<int>& assoc,
    const std::vector<double>& prior) {
  const ModelOptions& mo = options_.model;
  const ObjectSearchModel& grown = *model_;
  std::vector<std::vector<Planner::Replay>> replays(
      static_cast<std::size_t>(options_.pomcp.threads));
  for (int t = 0; t < options_.pomcp.threads; ++t) {
    const auto& store = planner_->trajectories(t);
    auto& out = replays[static_cast<std::size_t>(t)];
    out.reserve(store.size());
    for (std::size_t i = 0; i < store.size(); ++i) {
      const auto& traj = store.trajectory(i);
      std::vector<SearchState> start{store.start_state(traj)};
      GrowParticles(start, first_new, m, assoc, prior, rng_);
      Planner::Replay r{start[0], {}};
      r.steps.reserve(traj.num_steps);
      SearchState s = start[0];
      for (std::uint32_t k = 0; k < traj.num_steps; ++k) {
        const auto& st = store.step(traj, k);
        Planner::ReplayStepRecord rec{st.observation, st.reward, st.action,
                                      st.in_tree,     st.terminal, false};
        if (!st.terminal) {
          SearchState next = s;
          bool terminal = false;
          grown.Transition(next, st.action, &terminal);
          SearchObservation& o = rec.observation;
          // A particle whose target became a new object has no guessed object any more.
          if (!grown.GuessPresent(next) && o.Mask(kGuess) != 0) {
            o.Clear(kGuess);
            rec.approximate = true;
          }
          // Would the new objects have hidden part of what the old ones showed?
          for (int j = 0; j < first_new && !rec.approximate; ++j) {
            const std::uint32_t mask = o.Mask(j);
            if (mask != 0 && (grown.VisibleOctants(next, j) & mask) != mask) {
              rec.approximate = true;
            }
          }
          // The new objects as seen from there, old objects occluding them.
          for (int j = first_new; j < grown.num_objects(); ++j) {
            const std::uint32_t mask = grown.VisibleOctants(next, j);
            if (mask == 0) continue;
            const double p = next.target == j ? mo.detection_true_positive
                                              : mo.detection_false_positive;
            o.Set(j, mask, rng_.Bernoulli(p));
          }
          grown.ApplyObservation(next, o);
          s = next;
        }
        r.steps.push_back(rec);
      }
      out.push_back(std::move(r));
    }
  }
  return replays;
}

void SearchSession::DrawGuesses(std::vector<SearchState>& states, Rng& rng) const {
  for (SearchState& s : states) {
    s.guess_center = grid_->SampleGuessCenter(rng).cast<float>();
    s.log_odds[kGuess].fill(0.0f);
  }
}

std::vector<double> SearchSession::TargetProbabilities() const {
  std::vector<double> p(objects_.size(), 0.0);
  if (particles_.empty()) return p;
  for (const SearchState& s : particles_) {
    if (s.target >= 0 && s.target < static_cast<int>(p.size())) {
      p[static_cast<std::size_t>(s.target)] += 1.0;
    }
  }
  for (double& v : p) v /= static_cast<double>(particles_.size());
  return p;
}

ActionChoice SearchSession::Describe(Action a) const {
  ActionChoice c;
  c.action = a;
  if (a == kNoAction) return c;
  c.kind = model_->Decode(a, &c.index);
  if (c.kind == ObjectSearchModel::Kind::kRemove || c.kind == ObjectSearchModel::Kind::kDeclare) {
    c.object_id = objects_[static_cast<std::size_t>(c.index)].id;
  }
  c.done = c.kind == ObjectSearchModel::Kind::kDeclare ||
           c.kind == ObjectSearchModel::Kind::kDeclareGuess;
  return c;
}

absl::StatusOr<SessionStep> SearchSession::Step(const Measurement& m, const StopCondition& stop) {
  if (done_) {
    return absl::FailedPreconditionError(
        fmt::format("the search ended after {} steps; start a new session", steps_));
  }
  if (absl::Status s = CheckMeasurement(m); !s.ok()) return s;
  const auto start = std::chrono::steady_clock::now();
  SessionStep st;

  int new_count = 0;
  std::vector<int> assoc = Associate(m, &new_count);
  if (objects_.size() + static_cast<std::size_t>(new_count) > static_cast<std::size_t>(kMaxObjects)) {
    return absl::ResourceExhaustedError(
        fmt::format("{} objects known and {} new: a session tracks at most {}", objects_.size(),
                    new_count, kMaxObjects));
  }
  // From here on nothing fails: the session changes.
  config_ = m.config;
  int last_index = 0;
  if (last_action_ != kNoAction &&
      model_->Decode(last_action_, &last_index) == ObjectSearchModel::Kind::kRemove &&
      m.last_action_outcome == ActionOutcome::kSucceeded) {
    objects_[static_cast<std::size_t>(last_index)].removed = true;
  }
  const int old_count = static_cast<int>(objects_.size());
  for (std::size_t k = 0; k < m.objects.size(); ++k) {
    if (assoc[k] >= 0) {
      TrackedObject& o = objects_[static_cast<std::size_t>(assoc[k])];
      o.moveability = m.objects[k].moveability;
      ++o.times_seen;
      continue;
    }
    TrackedObject o;
    o.id = next_object_id_++;
    o.track_id = m.objects[k].track_id;
    o.box = m.objects[k].box;
    o.moveability = m.objects[k].moveability;
    o.times_seen = 1;
    assoc[k] = static_cast<int>(objects_.size());
    objects_.push_back(o);
  }

  // The grid world's prior for the new objects, then its update from this view.
  const std::vector<float> mass = grid_->Probabilities();
  std::vector<double> prior;
  for (int j = old_count; j < static_cast<int>(objects_.size()); ++j) {
    const Box& b = objects_[static_cast<std::size_t>(j)].box;
    double p = 0.0;
    for (int r = 0; r < grid_->rows(); ++r) {
      for (int c = 0; c < grid_->cols(); ++c) {
        const Eigen::Vector2d xy = grid_->CellCenter(r, c);
        if (b.FootprintContains(xy.x(), xy.y())) {
          p += mass[static_cast<std::size_t>(r * grid_->cols() + c)];
        }
      }
    }
    prior.push_back(std::clamp(p, 1e-3, 0.999));
  }
  {
    std::vector<GridObject> seen;
    std::vector<int> measured(objects_.size(), -1);
    for (std::size_t k = 0; k < assoc.size(); ++k) measured[static_cast<std::size_t>(assoc[k])] = static_cast<int>(k);
    for (std::size_t j = 0; j < objects_.size(); ++j) {
      if (objects_[j].removed) continue;
      const int k = measured[j];
      const bool visible = k >= 0 && m.objects[static_cast<std::size_t>(k)].visible_octants != 0;
      const bool target =
          visible && m.objects[static_cast<std::size_t>(k)].detection_probability >= 0.5;
      seen.push_back({objects_[j].box, target, visible});
    }
    grid_->Update(workspace_.CameraAt(config_), seen);
  }

  if (last_action_ == kNoAction) {
    // First observation: the belief starts here.
    if (absl::Status s = RebuildModel(); !s.ok()) return s;
    SearchState known = Representative();
    known.target = kGuess;
    particles_.assign(static_cast<std::size_t>(options_.pomcp.particles), known);
    GrowParticles(particles_, 0, m, assoc, prior, rng_);
    DrawGuesses(particles_, rng_);
    planner_->Reset(particles_);
  } else {
    const SearchObservation o_old =
        RealObservation(*model_, Representative(), m, assoc, 0, old_count);
    UpdateParticles(o_old, m.last_action_outcome, &st);
    st.inherited_visits = planner_->AdvanceTree(last_action_, o_old);
    if (new_count > 0) {
      if (absl::Status s = RebuildModel(); !s.ok()) return s;
      GrowParticles(particles_, old_count, m, assoc, prior, rng_);
      DrawGuesses(particles_, rng_);
      if (options_.pomcp.record_trajectories) {
        const auto replays = ExtendHistories(old_count, m, assoc, prior);
        const auto rs = planner_->Rebuild(particles_, replays);
        st.replayed = rs.replayed;
        st.replayed_approximate = rs.approximate;
        st.replay_seconds = rs.seconds;
        st.inherited_visits = planner_->tree().v(planner_->tree().root()).visits;
      } else {
        planner_->Reset(particles_);
        st.inherited_visits = 0;
      }
    } else {
      DrawGuesses(particles_, rng_);
      planner_->SetBelief(particles_);
    }
  }
  st.new_objects = new_count;
  st.particles = static_cast<int>(particles_.size());
  st.update_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() -
      st.replay_seconds;

  const PlanResult plan = planner_->Plan(stop);
  st.plan = plan.stats;
  st.action = Describe(plan.action);
  last_action_ = plan.action;
  ++steps_;
  if (st.action.done || steps_ >= options_.max_steps || plan.action == kNoAction) {
    st.action.done = true;
    done_ = true;
  }
  return st;
}

}  // namespace ferret::planner::object_search
