// SearchSession's snapshots: the versioned byte format of Snapshot and Restore, kept apart
// from the stepping logic in search_session.cc.
#include <cmath>
#include <cstddef>
#include <cstring>
#include <type_traits>

#include <fmt/format.h>

#include "planner/object_search/search_session.h"
#include "world/byte_codec.h"

namespace ferret::planner::object_search {

namespace {

constexpr std::uint64_t kSnapshotMagic = 0x31534e53'52524546ULL;  // "FERRSNS1"
// Version 3: the histories as the trajectory stores' flat arrays, copied as blocks (the layout
// sizes are in the snapshot and checked), start states once per distinct state.
// Version 4: each object's latest measured box after its first (version 3 is read with the
// latest box taken to be the first).
// Version 5: the grid world's log-odds per (cell, support level); older snapshots hold one per
// cell, which every level of the cell takes. At the end, each object's failed removals (0
// before).
// Version 6: the quiet streak (SearchSession::QuietStreak) after the failed removals; older
// snapshots restore with none.
// Version 7: after the quiet streak, the model's objects (box and moveability as the model was
// last built with them: moveabilities are measured every step, the model is rebuilt only when
// objects appear), then per search thread how many of its histories (from the first) the last
// reroot kept (Pomcp::rerooted_trajectories): they are rebuilt as that reroot left them. Older
// snapshots restore with a model of the objects' latest moveabilities and every history
// rebuilt as run from the root (root children and particles the session did not have).
constexpr std::uint32_t kSnapshotVersion = 7;
constexpr std::uint32_t kOldestSnapshotVersion = 3;

static_assert(std::is_trivially_copyable_v<SearchState>);
static_assert(std::is_trivially_copyable_v<SearchObservation>);

void PutBox(world::ByteWriter& w, const Box& b) {
  for (int i = 0; i < 3; ++i) w.Put(b.center[i]);
  w.Put(b.yaw);
  for (int i = 0; i < 3; ++i) w.Put(b.extents[i]);
}

// What a snapshot's raw bytes may hold, checked before anything uses them: a damaged
// snapshot must fail its restore, never index past the model's arrays (configurations,
// objects) or load a bool that is neither 0 nor 1.
bool ValidConfiguration(const Workspace& w, int base, int head, int lift) {
  return base >= 0 && base < static_cast<int>(w.base_poses.size()) && head >= 0 &&
         head < static_cast<int>(w.head_presets.size()) && lift >= 0 &&
         lift < static_cast<int>(w.lift_levels.size());
}

bool ValidState(const SearchState& s, const Workspace& w, std::size_t objects) {
  if (!ValidConfiguration(w, s.base, s.head, s.lift)) return false;
  if (s.target != kGuess && (s.target < 0 || static_cast<std::size_t>(s.target) >= objects)) {
    return false;
  }
  const std::uint32_t known = objects >= 32 ? ~0u : (1u << objects) - 1u;
  if ((s.movable & ~known) != 0 || (s.removed & ~known) != 0) return false;
  for (const float c : s.guess_center) {
    if (!std::isfinite(c)) return false;
  }
  for (const auto& octants : s.log_odds) {
    for (const float v : octants) {
      if (std::isnan(v)) return false;
    }
  }
  return true;
}

// The bools of a history step, read as the bytes they are.
template <typename Step>
bool ValidBools(const Step& step) {
  for (const std::size_t offset :
       {offsetof(Step, in_tree), offsetof(Step, terminal), offsetof(Step, approximate)}) {
    std::uint8_t byte = 0;
    std::memcpy(&byte, reinterpret_cast<const char*>(&step) + offset, 1);
    if (byte > 1) return false;
  }
  return true;
}

bool ValidBox(const Box& b) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(b.center[i]) || !(b.extents[i] > 0.0) || !std::isfinite(b.extents[i])) {
      return false;
    }
  }
  return std::isfinite(b.yaw);
}

bool GetBox(world::ByteReader& r, Box* b) {
  bool ok = true;
  for (int i = 0; i < 3; ++i) ok = ok && r.Get(&b->center[i]);
  ok = ok && r.Get(&b->yaw);
  for (int i = 0; i < 3; ++i) ok = ok && r.Get(&b->extents[i]);
  return ok;
}

}  // namespace

std::string SearchSession::Snapshot() const {
  std::string out;
  Snapshot([&out](std::string_view piece) { out.append(piece); });
  return out;
}

void SearchSession::Snapshot(const std::function<void(std::string_view)>& sink) const {
  world::ByteWriter w(sink);
  w.Put(kSnapshotMagic);
  w.Put(kSnapshotVersion);
  w.Put(static_cast<std::int32_t>(steps_));
  w.Put(static_cast<std::uint8_t>(done_));
  w.Put(static_cast<std::int32_t>(last_action_));
  w.Put(next_object_id_);
  w.Put(static_cast<std::int32_t>(config_.base));
  w.Put(static_cast<std::int32_t>(config_.head));
  w.Put(static_cast<std::int32_t>(config_.lift));
  w.Put(rng_.state());
  w.Put(static_cast<std::uint64_t>(objects_.size()));
  for (const TrackedObject& o : objects_) {
    w.Put(o.id);
    w.Put(o.track_id);
    PutBox(w, o.box);
    PutBox(w, o.latest_box);
    w.Put(o.moveability);
    w.Put(static_cast<std::int32_t>(o.times_seen));
    w.Put(static_cast<std::uint8_t>(o.removed));
    w.Put(o.prior);
    w.Put(o.log_likelihood_ratio);
  }
  const std::vector<float>& grid = grid_->raw_log_odds();
  w.Put(static_cast<std::uint64_t>(grid.size()));
  for (float v : grid) w.Put(v);
  w.Put(knowledge_);
  w.Put(static_cast<std::uint64_t>(particles_.size()));
  for (const SearchState& s : particles_) w.Put(s);
  const std::vector<Rng::StateWords> rngs = planner_->GeneratorStates();
  w.Put(static_cast<std::uint64_t>(rngs.size()));
  for (const Rng::StateWords& r : rngs) w.Put(r);
  using Store = std::remove_cvref_t<decltype(planner_->trajectories(0))>;
  std::size_t history_bytes = 0;
  for (int t = 0; t < planner_->threads(); ++t) {
    const Store& store = planner_->trajectories(t);
    history_bytes += 48 + store.num_states() * sizeof(SearchState) +
                     store.size() * sizeof(Store::Trajectory) +
                     store.num_steps() * sizeof(Store::Step);
  }
  w.Reserve(history_bytes);
  w.Put(static_cast<std::uint32_t>(sizeof(Store::Trajectory)));
  w.Put(static_cast<std::uint32_t>(sizeof(Store::Step)));
  for (int t = 0; t < planner_->threads(); ++t) {
    const Store& store = planner_->trajectories(t);
    w.Put(static_cast<std::uint64_t>(store.num_states()));
    store.raw_states().ForEachBlock([&](const auto* p, std::size_t k) { w.PutArray(p, k); });
    w.Put(static_cast<std::uint64_t>(store.size()));
    store.raw_trajectories().ForEachBlock([&](const auto* p, std::size_t k) { w.PutArray(p, k); });
    w.Put(static_cast<std::uint64_t>(store.num_steps()));
    store.raw_steps().ForEachBlock([&](const auto* p, std::size_t k) { w.PutArray(p, k); });
  }
  // Since version 5, after the histories: each object's failed removals.
  w.Put(static_cast<std::uint64_t>(objects_.size()));
  for (const TrackedObject& o : objects_) w.Put(static_cast<std::int32_t>(o.failed_removals));
  w.Put(static_cast<std::int32_t>(quiet_.steps));
  w.Put(static_cast<std::uint64_t>(quiet_.probabilities.size()));
  for (double p : quiet_.probabilities) w.Put(p);
  w.Put(static_cast<std::uint64_t>(quiet_.visited.size()));
  for (const Configuration& c : quiet_.visited) {
    w.Put(static_cast<std::int32_t>(c.base));
    w.Put(static_cast<std::int32_t>(c.head));
    w.Put(static_cast<std::int32_t>(c.lift));
  }
  w.Put(static_cast<std::uint64_t>(model_->objects().size()));
  for (const KnownObject& k : model_->objects()) {
    PutBox(w, k.box);
    w.Put(k.moveability);
  }
  for (int t = 0; t < planner_->threads(); ++t) {
    w.Put(static_cast<std::uint64_t>(planner_->rerooted_trajectories(t)));
  }
  w.Flush();
}

absl::StatusOr<std::unique_ptr<SearchSession>> SearchSession::Restore(const Workspace& workspace,
                                                                      const SessionOptions& options,
                                                                      std::uint64_t seed,
                                                                      std::string_view bytes) {
  auto created = Create(workspace, options, seed);
  if (!created.ok()) return created.status();
  std::unique_ptr<SearchSession> s = *std::move(created);
  world::ByteReader r(bytes);
  const auto corrupt = [](const char* what) {
    return absl::InvalidArgumentError(fmt::format("not a session snapshot: {}", what));
  };
  std::uint64_t magic = 0;
  std::uint32_t version = 0;
  if (!r.Get(&magic) || magic != kSnapshotMagic) return corrupt("bad magic");
  if (!r.Get(&version) || version < kOldestSnapshotVersion || version > kSnapshotVersion) {
    return corrupt("unknown version");
  }
  std::int32_t steps = 0, last_action = 0, base = 0, head = 0, lift = 0;
  std::uint8_t done = 0;
  Rng::StateWords rng_state{};
  if (!r.Get(&steps) || !r.Get(&done) || !r.Get(&last_action) || !r.Get(&s->next_object_id_) ||
      !r.Get(&base) || !r.Get(&head) || !r.Get(&lift) || !r.Get(&rng_state)) {
    return corrupt("truncated header");
  }
  if (steps < 0 || done > 1 || !ValidConfiguration(workspace, base, head, lift)) {
    return corrupt("header out of range");
  }
  s->steps_ = steps;
  s->done_ = done != 0;
  s->last_action_ = last_action;
  s->config_ = {base, head, lift};
  s->rng_.set_state(rng_state);
  std::uint64_t n = 0;
  if (!r.GetCount(&n, 8) || n > static_cast<std::uint64_t>(kMaxObjects)) {
    return corrupt("object count");
  }
  for (std::uint64_t i = 0; i < n; ++i) {
    TrackedObject o;
    std::int32_t seen = 0;
    std::uint8_t removed = 0;
    if (!r.Get(&o.id) || !r.Get(&o.track_id) || !GetBox(r, &o.box)) {
      return corrupt("truncated object");
    }
    o.latest_box = o.box;
    if ((version >= 4 && !GetBox(r, &o.latest_box)) || !r.Get(&o.moveability) || !r.Get(&seen) ||
        !r.Get(&removed) || !r.Get(&o.prior) || !r.Get(&o.log_likelihood_ratio)) {
      return corrupt("truncated object");
    }
    if (!ValidBox(o.box) || !ValidBox(o.latest_box) || !(o.moveability >= 0.0) ||
        !(o.moveability <= 1.0) || seen < 0 || removed > 1 || !std::isfinite(o.prior) ||
        std::isnan(o.log_likelihood_ratio)) {
      return corrupt("object out of range");
    }
    o.times_seen = seen;
    o.removed = removed != 0;
    s->objects_.push_back(o);
  }
  if (absl::Status st = s->RebuildModel(); !st.ok()) return st;
  if (!r.GetCount(&n, sizeof(float))) return corrupt("grid size");
  std::vector<float> grid(n);
  for (float& v : grid) r.Get(&v);
  if (absl::Status st =
          version >= 5 ? s->grid_->SetRawLogOdds(std::move(grid)) : s->grid_->SetCellLogOdds(grid);
      !st.ok()) {
    return corrupt("grid world of another workspace or resolution");
  }
  if (!r.Get(&s->knowledge_)) return corrupt("truncated knowledge");
  if (!ValidState(s->knowledge_, workspace, s->objects_.size())) {
    return corrupt("knowledge out of range");
  }
  if (!r.GetCount(&n, sizeof(SearchState))) return corrupt("particle count");
  s->particles_.resize(n);
  for (SearchState& p : s->particles_) {
    if (!r.Get(&p) || !ValidState(p, workspace, s->objects_.size())) {
      return corrupt("particle out of range");
    }
  }
  if (!r.GetCount(&n, sizeof(Rng::StateWords)) ||
      n != static_cast<std::uint64_t>(s->planner_->threads()) + 1) {
    return corrupt("generator count (another thread count?)");
  }
  std::vector<Rng::StateWords> rngs(n);
  for (Rng::StateWords& g : rngs) r.Get(&g);
  std::vector<std::vector<Planner::Replay>> replays(
      static_cast<std::size_t>(s->planner_->threads()));
  using Store = std::remove_cvref_t<decltype(s->planner_->trajectories(0))>;
  std::uint32_t trajectory_size = 0, step_size = 0;
  if (!r.Get(&trajectory_size) || !r.Get(&step_size) ||
      trajectory_size != sizeof(Store::Trajectory) || step_size != sizeof(Store::Step)) {
    return corrupt("histories written by a build with another memory layout");
  }
  for (auto& list : replays) {
    std::uint64_t n_states = 0, n_trajectories = 0, n_steps = 0;
    if (!r.GetCount(&n_states, sizeof(SearchState))) return corrupt("history state count");
    std::vector<SearchState> starts(n_states);
    if (!r.GetArray(starts.data(), starts.size())) return corrupt("truncated history states");
    for (const SearchState& start : starts) {
      if (!ValidState(start, workspace, s->objects_.size())) {
        return corrupt("history state out of range");
      }
    }
    if (!r.GetCount(&n_trajectories, sizeof(Store::Trajectory))) return corrupt("history count");
    std::vector<Store::Trajectory> trajectories(n_trajectories);
    if (!r.GetArray(trajectories.data(), trajectories.size()))
      return corrupt("truncated histories");
    if (!r.GetCount(&n_steps, sizeof(Store::Step))) return corrupt("history step count");
    std::vector<Store::Step> records(n_steps);
    if (!r.GetArray(records.data(), records.size())) return corrupt("truncated history steps");
    for (const Store::Step& step : records) {
      if (!ValidBools(step) || step.action < 0 || step.action >= s->model_->NumActions() ||
          std::isnan(step.reward)) {
        return corrupt("history step out of range");
      }
    }
    list.resize(n_trajectories);
    for (std::size_t i = 0; i < trajectories.size(); ++i) {
      const Store::Trajectory& t = trajectories[i];
      if (t.first_state >= starts.size() || t.first_step > records.size() ||
          t.num_steps > records.size() - t.first_step) {
        return corrupt("history out of range");
      }
      Planner::Replay& h = list[i];
      h.start = starts[t.first_state];
      h.steps.resize(t.num_steps);
      for (std::uint32_t k = 0; k < t.num_steps; ++k) {
        const Store::Step& st = records[t.first_step + k];
        h.steps[k] = {st.observation, st.reward,   st.action,
                      st.in_tree,     st.terminal, st.approximate};
      }
    }
  }
  if (version >= 5) {
    if (!r.GetCount(&n, sizeof(std::int32_t)) || n != s->objects_.size()) {
      return corrupt("failed-removal count");
    }
    for (TrackedObject& o : s->objects_) {
      std::int32_t failed = 0;
      if (!r.Get(&failed) || failed < 0) return corrupt("failed removals");
      o.failed_removals = failed;
    }
  }
  if (version >= 6) {
    std::int32_t quiet = 0;
    if (!r.Get(&quiet) || quiet < 0) return corrupt("quiet steps");
    s->quiet_.steps = quiet;
    if (!r.GetCount(&n, sizeof(double)) || n > s->objects_.size() + 1) {
      return corrupt("quiet probability count");
    }
    s->quiet_.probabilities.resize(n);
    for (double& p : s->quiet_.probabilities) {
      if (!r.Get(&p) || !std::isfinite(p)) return corrupt("quiet probabilities");
    }
    if (!r.GetCount(&n, 3 * sizeof(std::int32_t))) return corrupt("quiet configuration count");
    s->quiet_.visited.resize(n);
    for (Configuration& c : s->quiet_.visited) {
      std::int32_t b = 0, h = 0, l = 0;
      if (!r.Get(&b) || !r.Get(&h) || !r.Get(&l) || !ValidConfiguration(workspace, b, h, l)) {
        return corrupt("quiet configuration");
      }
      c = {b, h, l};
    }
  }
  if (version >= 7) {
    if (!r.GetCount(&n, 8 * sizeof(double)) || n != s->objects_.size()) {
      return corrupt("model object count");
    }
    std::vector<KnownObject> known(n);
    for (KnownObject& k : known) {
      if (!GetBox(r, &k.box) || !r.Get(&k.moveability) || !ValidBox(k.box) ||
          !(k.moveability >= 0.0) || !(k.moveability <= 1.0)) {
        return corrupt("model objects");
      }
    }
    if (absl::Status st = s->RebuildModel(std::move(known)); !st.ok()) return st;
    for (auto& list : replays) {
      std::uint64_t rerooted = 0;
      if (!r.Get(&rerooted) || rerooted > list.size()) return corrupt("rerooted history count");
      for (std::uint64_t i = 0; i < rerooted; ++i) list[i].rerooted = true;
    }
  }
  if (!r.done()) return corrupt("trailing bytes");
  if (!s->particles_.empty()) s->planner_->Rebuild(s->particles_, replays);
  s->planner_->SetGeneratorStates(rngs);
  return s;
}

}  // namespace ferret::planner::object_search
