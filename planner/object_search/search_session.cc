#include "planner/object_search/search_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "planner/object_search/history_extension.h"

namespace ferret::planner::object_search {

PomcpOptions SessionOptions::DefaultPomcpOptions() {
  PomcpOptions o;
  o.exploration = -1.0;             // the session uses R_max (ModelOptions::reward_declare)
  o.belief_distance_weight = -1.0;  // = the exploration constant, for gpomcp
  o.max_depth = 50;
  o.rollout_max_depth = 50;
  o.particles = 500;
  // The session weighs and resamples its belief itself (AdvanceTree, SetBelief): particles
  // kept at the root's children would be ~800 bytes each, up to 500 per child, never read
  // (110-120 MB per search thread at ~250k simulations a step).
  o.max_particles_per_node = 0;
  o.rejection_attempts_per_particle = 0;  // the session weighs and resamples itself
  o.rollout_knowledge = Knowledge::kPreferred;
  o.node_budget = 2'000'000;
  return o;
}

absl::Status SessionOptions::Validate() const {
  if (absl::Status s = pomcp.Validate(); !s.ok()) return s;
  if (absl::Status s = model.Validate(); !s.ok()) return s;
  if (absl::Status s = grid.Validate(); !s.ok()) return s;
  if (!allow_coarse_grid &&
      grid.resolution >= std::min(model.target_size.x(), model.target_size.y())) {
    return absl::InvalidArgumentError(fmt::format(
        "GridWorldOptions::resolution = {}, must be below the target's smallest x/y size {} "
        "(appendix H: coarser grids lose the target)",
        grid.resolution, std::min(model.target_size.x(), model.target_size.y())));
  }
  if (avoid_revisits_after < 0) {
    return absl::InvalidArgumentError(fmt::format(
        "SessionOptions::avoid_revisits_after = {}, must be >= 0", avoid_revisits_after));
  }
  if (!(refresh_slabs_up_to >= 0.0)) {
    return absl::InvalidArgumentError(
        fmt::format("SessionOptions::refresh_slabs_up_to = {}, must be >= 0", refresh_slabs_up_to));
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

absl::StatusOr<std::unique_ptr<SearchSession>> SearchSession::Create(const Workspace& workspace,
                                                                     const SessionOptions& options,
                                                                     std::uint64_t seed) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (absl::Status s = workspace.Validate(); !s.ok()) return s;
  if (absl::Status s = GridWorld::CheckSize(workspace, options.grid); !s.ok()) return s;
  std::unique_ptr<SearchSession> session(new SearchSession(workspace, options, seed));
  if (absl::Status s = session->RebuildModel(); !s.ok()) return s;
  return session;
}

SearchSession::SearchSession(const Workspace& workspace, const SessionOptions& options,
                             std::uint64_t seed)
    : workspace_(workspace), options_(options), rng_(seed), planner_seed_(rng_()) {
  const PlannerVariant& variant = Variant(options_.planner);
  PomcpOptions& p = options_.pomcp;
  if (p.exploration < 0.0) p.exploration = options_.model.reward_declare;
  if (variant.belief_distance_term) {
    if (p.belief_distance_weight < 0.0) p.belief_distance_weight = p.exploration;
  } else {
    p.belief_distance_weight = 0.0;
  }
  // Every planner records its simulations: gpomcp replays them when objects appear, and all
  // of them rebuild their trees from them when a session is restored from a snapshot.
  p.record_trajectories = true;
  p.compact_rollouts = true;
  p.record_states = false;  // histories are rebuilt with the model's ReplayStep
  replays_on_growth_ = variant.replays_on_growth;
  options_.model.use_guess = variant.uses_guess;
  config_ = workspace_.initial;
  grid_ = std::make_unique<GridWorld>(workspace_, options_.grid, options_.model.target_size);
}

absl::Status SearchSession::RebuildModel() {
  std::vector<KnownObject> known;
  known.reserve(objects_.size());
  for (const TrackedObject& o : objects_) {
    known.push_back({o.box, o.BelievedMoveability(options_.model.failed_removal_discount)});
  }
  return RebuildModel(std::move(known));
}

absl::Status SearchSession::RebuildModel(std::vector<KnownObject> known) {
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
    for (std::size_t k = 0; k < i && o.track_id != 0; ++k) {
      if (m.objects[k].track_id == o.track_id) {
        return absl::InvalidArgumentError(
            fmt::format("objects[{}] and objects[{}] have the same track_id {}", k, i, o.track_id));
      }
    }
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
      return absl::InvalidArgumentError(
          fmt::format("objects[{}].visible_octants = {:#x}, only the low 8 bits may be set", i,
                      o.visible_octants));
    }
  }
  return absl::OkStatus();
}

void SearchSession::RefreshSlabs() {
  // A slab must turn into a body at least this much thicker: measurement noise on a thin
  // object's box does not change the model.
  constexpr double kThicker = 0.01;
  if (!(options_.refresh_slabs_up_to > 0)) return;
  for (TrackedObject& o : objects_) {
    const double first = o.box.extents.minCoeff();
    if (o.removed || first > options_.refresh_slabs_up_to ||
        o.latest_box.extents.minCoeff() < first + kThicker) {
      continue;
    }
    o.box = o.latest_box;
  }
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

void SearchSession::DropRemovedObjects(std::vector<int>& assoc, int left_out) {
  std::vector<int> index(objects_.size(), -1);
  std::vector<TrackedObject> kept;
  SearchState k = knowledge_;
  k.removed = 0;
  k.movable = 0;
  for (std::size_t j = 0; j < objects_.size(); ++j) {
    if (objects_[j].removed) continue;
    const int to = static_cast<int>(kept.size());
    index[j] = to;
    k.log_odds[static_cast<std::size_t>(to)] = knowledge_.log_odds[j];
    if ((knowledge_.movable >> j) & 1u) k.movable |= 1u << to;
    kept.push_back(objects_[j]);
  }
  for (std::size_t j = kept.size(); j < static_cast<std::size_t>(kMaxObjects); ++j) {
    k.log_odds[j] = {};
  }
  if (k.target >= 0 && k.target != kGuess) {
    const int to = index[static_cast<std::size_t>(k.target)];
    k.target = static_cast<std::int8_t>(to >= 0 ? to : kGuess);
  }
  for (int& a : assoc) {
    if (a < 0) continue;
    const int to = index[static_cast<std::size_t>(a)];
    a = to >= 0 ? to : left_out;
  }
  objects_ = std::move(kept);
  knowledge_ = k;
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

std::vector<int> SearchSession::MeasuredIndex(const std::vector<int>& assoc) const {
  std::vector<int> measured(objects_.size(), -1);
  for (std::size_t k = 0; k < assoc.size(); ++k) {
    if (assoc[k] >= 0) measured[static_cast<std::size_t>(assoc[k])] = static_cast<int>(k);
  }
  return measured;
}

SearchObservation SearchSession::RealObservation(const ObjectSearchModel& model,
                                                 const SearchState& rep, const Measurement& m,
                                                 const std::vector<int>& assoc, int first,
                                                 int last) const {
  SearchObservation o;
  const std::vector<int> measured = MeasuredIndex(assoc);
  for (int j = first; j < last; ++j) {
    const std::uint32_t mask = model.VisibleOctants(rep, j);
    if (mask == 0) continue;
    const int k = measured[static_cast<std::size_t>(j)];
    const bool detected = model.DetectorSees(mask) && k >= 0 &&
                          m.objects[static_cast<std::size_t>(k)].detection_probability >= 0.5;
    o.Set(j, mask, detected);
  }
  return o;
}

SearchObservation SearchSession::JudgedObservation(const ObjectSearchModel& model,
                                                   const SearchState& rep, const Measurement& m,
                                                   const std::vector<int>& assoc, int first,
                                                   int last) const {
  SearchObservation o;
  const std::vector<int> measured = MeasuredIndex(assoc);
  for (int j = first; j < last; ++j) {
    const std::uint32_t mask = model.VisibleOctants(rep, j);
    const int k = measured[static_cast<std::size_t>(j)];
    const MeasuredObject* seen = k >= 0 ? &m.objects[static_cast<std::size_t>(k)] : nullptr;
    const bool model_judges = model.DetectorSees(mask);
    const bool measured_judges = seen != nullptr && model.DetectorSees(seen->visible_octants);
    if (seen != nullptr && seen->detection_probability >= 0.5 &&
        (model_judges || measured_judges)) {
      o.Set(j, model_judges ? mask : 0xFFu, true);
    } else if (model_judges && (seen == nullptr || measured_judges)) {
      o.Set(j, mask, false);
    }
  }
  return o;
}

std::vector<double> SearchSession::PosteriorWeights() const {
  std::vector<double> w;
  w.reserve(objects_.size() + 1);
  double claimed = 0.0;
  double max_llr = 0.0;
  for (const TrackedObject& o : objects_) max_llr = std::max(max_llr, o.log_likelihood_ratio);
  // Weights scaled by exp(-max_llr) so that long runs of detections cannot overflow.
  for (const TrackedObject& o : objects_) {
    w.push_back(o.prior * std::exp(o.log_likelihood_ratio - max_llr));
    claimed += o.prior;
  }
  w.push_back(std::max(1e-6, 1.0 - claimed) * std::exp(-max_llr));
  return w;
}

std::vector<double> SearchSession::TargetProbabilities() const {
  std::vector<double> w = PosteriorWeights();
  double total = 0.0;
  for (double v : w) total += v;
  w.pop_back();
  for (double& v : w) v /= total;
  return w;
}

void SearchSession::DrawParticles(const std::vector<double>& weights) {
  const double failure_discount = options_.model.failed_removal_discount;
  double total = 0.0;
  for (double v : weights) total += v;
  particles_.assign(static_cast<std::size_t>(options_.pomcp.particles), knowledge_);
  for (SearchState& s : particles_) {
    double u = rng_.Uniform01() * total;
    s.target = kGuess;
    for (std::size_t j = 0; j + 1 < weights.size(); ++j) {
      if (u < weights[j]) {
        s.target = static_cast<std::int8_t>(j);
        break;
      }
      u -= weights[j];
    }
    s.movable = 0;
    for (std::size_t j = 0; j < objects_.size(); ++j) {
      if (rng_.Bernoulli(objects_[j].BelievedMoveability(failure_discount))) s.movable |= 1u << j;
    }
    s.set_guess_center(grid_->SampleGuessCenter(rng_));
    s.log_odds[kGuess].fill(0.0f);
  }
}

void SearchSession::ExtendState(SearchState& s, int first_new, const SearchObservation& seen_new,
                                const std::vector<double>& weights, Rng& rng) const {
  const int n = static_cast<int>(objects_.size());
  for (int j = first_new; j < n; ++j) {
    s.log_odds[static_cast<std::size_t>(j)].fill(0.0f);
    if (rng.Bernoulli(objects_[static_cast<std::size_t>(j)].BelievedMoveability(
            options_.model.failed_removal_discount))) {
      s.movable |= 1u << j;
    }
  }
  if (s.target == kGuess) {
    // The target was not among the old objects: it is one of the new ones, or still
    // elsewhere, with the posterior's odds.
    double total = weights.back();
    for (int j = first_new; j < n; ++j) total += weights[static_cast<std::size_t>(j)];
    double u = rng.Uniform01() * total;
    for (int j = first_new; j < n; ++j) {
      if (u < weights[static_cast<std::size_t>(j)]) {
        s.target = static_cast<std::int8_t>(j);
        break;
      }
      u -= weights[static_cast<std::size_t>(j)];
    }
  }
  model_->ApplyObservation(s, seen_new);
}

std::vector<std::vector<SearchSession::Planner::Replay>> SearchSession::ExtendHistories(
    int first_new, const SearchObservation& seen_new, const std::vector<double>& weights) {
  const ObjectSearchModel& grown = *model_;
  std::vector<std::vector<Planner::Replay>> replays(
      static_cast<std::size_t>(options_.pomcp.threads));
  for (int t = 0; t < options_.pomcp.threads; ++t) {
    const auto& store = planner_->trajectories(t);
    auto& out = replays[static_cast<std::size_t>(t)];
    out.reserve(store.size());
    for (std::size_t i = 0; i < store.size(); ++i) {
      const auto& traj = store.trajectory(i);
      SearchState s = store.start_state(traj);
      ExtendState(s, first_new, seen_new, weights, rng_);
      Planner::Replay r{s, {}};
      r.steps.reserve(traj.num_steps);
      for (std::uint32_t k = 0; k < traj.num_steps; ++k) {
        const auto& st = store.step(traj, k);
        Planner::ReplayStepRecord rec{st.observation, st.reward,   st.action,
                                      st.in_tree,     st.terminal, false};
        if (!st.terminal) {
          rec.approximate =
              ExtendRecordedStep(grown, first_new, st.action, s, rec.observation, rng_);
        }
        r.steps.push_back(rec);
      }
      out.push_back(std::move(r));
    }
  }
  return replays;
}

void SearchSession::TrackQuietSteps(std::vector<double> p, bool scene_changed) {
  constexpr double kMoved = 0.01;  // a change of P(target) that counts
  double elsewhere = 1.0;
  for (double v : p) elsewhere -= v;
  p.push_back(elsewhere);
  bool moved = scene_changed || p.size() != quiet_.probabilities.size();
  for (std::size_t i = 0; !moved && i < p.size(); ++i) {
    moved = std::abs(p[i] - quiet_.probabilities[i]) >= kMoved;
  }
  if (moved) {
    quiet_.probabilities = std::move(p);
    quiet_.visited.assign(1, config_);
    quiet_.steps = 0;
    return;
  }
  ++quiet_.steps;
  if (std::find(quiet_.visited.begin(), quiet_.visited.end(), config_) == quiet_.visited.end()) {
    quiet_.visited.push_back(config_);
  }
}

bool SearchSession::RevisitsQuietView(Action a) const {
  const ActionChoice c = Describe(a);
  if (!c.IsMove()) return false;
  const Configuration next = c.After(config_);
  return std::find(quiet_.visited.begin(), quiet_.visited.end(), next) != quiet_.visited.end();
}

Configuration ActionChoice::After(Configuration c) const {
  switch (kind) {
    case ObjectSearchModel::Kind::kMoveBase:
      c.base = index;
      break;
    case ObjectSearchModel::Kind::kMoveHead:
      c.head = index;
      break;
    case ObjectSearchModel::Kind::kMoveLift:
      c.lift = index;
      break;
    default:
      break;
  }
  return c;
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

absl::StatusOr<ActionChoice> SearchSession::OverrideLastAction(ObjectSearchModel::Kind kind,
                                                               int index) {
  if (steps_ == 0) {
    return absl::FailedPreconditionError("no action to override before the first step");
  }
  using Kind = ObjectSearchModel::Kind;
  auto count = [&]() -> std::size_t {
    switch (kind) {
      case Kind::kMoveBase:
        return workspace_.base_poses.size();
      case Kind::kMoveHead:
        return workspace_.head_presets.size();
      case Kind::kMoveLift:
        return workspace_.lift_levels.size();
      case Kind::kRemove:
      case Kind::kDeclare:
        return objects_.size();
      case Kind::kDeclareGuess:
        return 1;
    }
    return 0;
  }();
  if (index < 0 || static_cast<std::size_t>(index) >= count) {
    return absl::InvalidArgumentError(
        fmt::format("override index {} out of range: {} choices", index, count));
  }
  if ((kind == Kind::kRemove || kind == Kind::kDeclare) &&
      objects_[static_cast<std::size_t>(index)].removed) {
    return absl::InvalidArgumentError(
        fmt::format("object {} was removed", objects_[static_cast<std::size_t>(index)].id));
  }
  Action a = kNoAction;
  switch (kind) {
    case Kind::kMoveBase:
      a = model_->MoveBase(index);
      break;
    case Kind::kMoveHead:
      a = model_->MoveHead(index);
      break;
    case Kind::kMoveLift:
      a = model_->MoveLift(index);
      break;
    case Kind::kRemove:
      a = model_->Remove(index);
      break;
    case Kind::kDeclare:
      a = model_->Declare(index);
      break;
    case Kind::kDeclareGuess:
      a = model_->DeclareGuess();
      break;
  }
  last_action_ = a;
  ActionChoice c = Describe(a);
  // The step limit still ends the search; a declaration ends it too. An override of the last
  // action of a finished search can only change which declaration ended it.
  done_ = c.done || steps_ >= options_.max_steps;
  c.done = done_;
  return c;
}

std::string SearchSession::ActionName(const ActionChoice& a) const {
  if (a.action == kNoAction) return "none";
  const auto i = static_cast<std::size_t>(a.index);
  switch (a.kind) {
    case ObjectSearchModel::Kind::kMoveBase:
      return "move_base " + workspace_.base_poses[i].name;
    case ObjectSearchModel::Kind::kMoveHead:
      return "move_head " + workspace_.head_presets[i].name;
    case ObjectSearchModel::Kind::kMoveLift:
      return "move_lift " + workspace_.lift_levels[i].name;
    case ObjectSearchModel::Kind::kRemove:
      return fmt::format("remove object {}", a.object_id);
    case ObjectSearchModel::Kind::kDeclare:
      return fmt::format("declare object {}", a.object_id);
    case ObjectSearchModel::Kind::kDeclareGuess:
      return "declare guess";
  }
  return "unknown";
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
  // From here on nothing fails: the session changes.
  config_ = m.config;
  knowledge_.base = static_cast<std::int8_t>(config_.base);
  knowledge_.head = static_cast<std::int8_t>(config_.head);
  knowledge_.lift = static_cast<std::int8_t>(config_.lift);
  int last_index = 0;
  bool scene_changed = new_count > 0;
  if (last_action_ != kNoAction &&
      model_->Decode(last_action_, &last_index) == ObjectSearchModel::Kind::kRemove &&
      m.last_action_outcome == ActionOutcome::kSucceeded) {
    scene_changed = true;
    objects_[static_cast<std::size_t>(last_index)].removed = true;
    knowledge_.removed |= 1u << last_index;
  } else if (last_action_ != kNoAction &&
             model_->Decode(last_action_, &last_index) == ObjectSearchModel::Kind::kRemove &&
             m.last_action_outcome == ActionOutcome::kFailed) {
    ++objects_[static_cast<std::size_t>(last_index)].failed_removals;
  }
  for (const std::uint64_t gone : m.gone_track_ids) {
    for (std::size_t j = 0; j < objects_.size(); ++j) {
      if (gone == 0 || objects_[j].track_id != gone || objects_[j].removed) continue;
      objects_[j].removed = true;
      knowledge_.removed |= 1u << j;
    }
  }

  // A session short of room for its new objects makes room by dropping the objects gone from
  // the table (removed, or found to be parts of others): their indices are taken by the new
  // ones, so the tree, whose histories name objects by index, starts afresh.
  constexpr int kLeftOut = -2;
  bool compacted = false;
  if (new_count > kMaxObjects - static_cast<int>(objects_.size()) &&
      std::any_of(objects_.begin(), objects_.end(),
                  [](const TrackedObject& o) { return o.removed; })) {
    DropRemovedObjects(assoc, kLeftOut);
    if (absl::Status s = RebuildModel(); !s.ok()) return s;
    compacted = true;
  }
  // Beyond kMaxObjects the new objects most likely to be the target are kept; the others are
  // left out of this step as if unseen (they come again with the next measurement).
  if (const int room = kMaxObjects - static_cast<int>(objects_.size()); new_count > room) {
    std::vector<int> fresh;
    for (std::size_t k = 0; k < assoc.size(); ++k) {
      if (assoc[k] < 0) fresh.push_back(static_cast<int>(k));
    }
    std::stable_sort(fresh.begin(), fresh.end(), [&m](int a, int b) {
      return m.objects[static_cast<std::size_t>(a)].detection_probability >
             m.objects[static_cast<std::size_t>(b)].detection_probability;
    });
    for (std::size_t i = static_cast<std::size_t>(std::max(room, 0)); i < fresh.size(); ++i) {
      assoc[static_cast<std::size_t>(fresh[i])] = kLeftOut;
    }
    st.left_out_objects = new_count - std::max(room, 0);
    new_count -= st.left_out_objects;
  }

  // New objects, with the grid world's mass under them (before this view) as their prior.
  const std::vector<float> mass = grid_->Probabilities();
  const int old_count = static_cast<int>(objects_.size());
  for (std::size_t k = 0; k < m.objects.size(); ++k) {
    if (assoc[k] == kLeftOut) continue;
    if (assoc[k] >= 0) {
      TrackedObject& o = objects_[static_cast<std::size_t>(assoc[k])];
      o.latest_box = m.objects[k].box;
      o.moveability = m.objects[k].moveability;
      ++o.times_seen;
      continue;
    }
    TrackedObject o;
    o.id = next_object_id_++;
    o.track_id = m.objects[k].track_id;
    o.box = m.objects[k].box;
    o.latest_box = o.box;
    o.moveability = m.objects[k].moveability;
    o.times_seen = 1;
    o.prior = std::clamp(grid_->MassUnder(mass, o.box), 1e-3, 0.999);
    assoc[k] = static_cast<int>(objects_.size());
    objects_.push_back(o);
  }
  {
    std::vector<GridObject> seen;
    std::vector<int> measured(objects_.size(), -1);
    for (std::size_t k = 0; k < assoc.size(); ++k) {
      if (assoc[k] >= 0) measured[static_cast<std::size_t>(assoc[k])] = static_cast<int>(k);
    }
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

  // The tree follows the real step (with the model the tree was built with), then the model
  // grows.
  const SearchState rep = Representative();
  const SearchObservation seen_old = RealObservation(*model_, rep, m, assoc, 0, old_count);
  const SearchObservation judged_old = JudgedObservation(*model_, rep, m, assoc, 0, old_count);
  if (last_action_ != kNoAction && !compacted) {
    st.kept_visits = planner_->AdvanceTree(last_action_, seen_old);
    st.inherited_visits = st.kept_visits;
  }
  if (new_count > 0) {
    RefreshSlabs();
    if (absl::Status s = RebuildModel(); !s.ok()) return s;
  }

  // What every particle shares, and the posterior over the target.
  const SearchObservation judged_new =
      JudgedObservation(*model_, rep, m, assoc, old_count, static_cast<int>(objects_.size()));
  model_->ApplyObservation(knowledge_, judged_old);
  model_->ApplyObservation(knowledge_, judged_new);
  for (int j = 0; j < static_cast<int>(objects_.size()); ++j) {
    const SearchObservation& o = j < old_count ? judged_old : judged_new;
    if (!model_->DetectorSees(o.Mask(j))) continue;
    objects_[static_cast<std::size_t>(j)].log_likelihood_ratio +=
        model_->DetectionLogLikelihoodRatio(o.Detected(j), model_->DetectionScale(rep, j));
  }
  const std::vector<double> weights = PosteriorWeights();
  DrawParticles(weights);

  if (last_action_ == kNoAction || compacted) {
    planner_->Reset(particles_);
    st.inherited_visits = 0;
  } else if (new_count > 0) {
    if (replays_on_growth_) {
      const auto replays = ExtendHistories(old_count, judged_new, weights);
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
    planner_->SetBelief(particles_);
  }
  st.new_objects = new_count;
  st.particles = static_cast<int>(particles_.size());
  std::vector<double> probabilities = TargetProbabilities();
  for (double p : probabilities)
    st.best_target_probability = std::max(st.best_target_probability, p);
  TrackQuietSteps(std::move(probabilities), scene_changed || compacted);
  st.quiet_steps = quiet_.steps;
  st.update_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() -
      st.replay_seconds;

  const PlanResult plan = planner_->Plan(stop);
  st.plan = plan.stats;
  Action chosen = plan.action;
  if (options_.avoid_revisits_after > 0 && quiet_.steps >= options_.avoid_revisits_after &&
      RevisitsQuietView(chosen)) {
    double best = -std::numeric_limits<double>::infinity();
    for (const ActionValue& v : plan.root) {
      if (v.visits == 0 || v.value <= best || RevisitsQuietView(v.action)) continue;
      best = v.value;
      chosen = v.action;
    }
    st.avoided_revisit = chosen != plan.action;
    if (st.avoided_revisit) st.plan.expected_value = best;
  }
  st.action = Describe(chosen);
  last_action_ = chosen;
  ++steps_;
  if (st.action.done || steps_ >= options_.max_steps || plan.action == kNoAction) {
    st.action.done = true;
    done_ = true;
  }
  return st;
}

}  // namespace ferret::planner::object_search
