// Pomcp: Partially Observable Monte Carlo Planning (Silver & Veness, NeurIPS 2010) over any
// GenerativeModel, with the extensions ferret needs:
// - the tree is vectors of nodes with a node budget (SearchTree);
// - the subtree of the executed (action, observation) is kept between steps, with its
//   statistics ("inherited" visits; POMCP 1.0 threw it away);
// - root parallelisation: `threads` independent trees searched at once from the same belief,
//   their root statistics merged for the decision;
// - optional recording of every simulation (TrajectoryStore), for GPOMCP's replay;
// - belief update: particles of the matching child, then rejection sampling from the previous
//   belief, then the model's local reinvigoration, each counted in UpdateStats.
//
// UCB1 in the tree: score(a) = Q(b,a) + C_N * sqrt(log N(b) / N(b,a)); unvisited actions first
// (a random one among them). Rollouts (appendix Algorithm 6) stop when gamma^j < C_r or
// j > C_max or at a terminal state. Particles are stored at the root's children only, which is
// all the next belief update reads.
//
// Reproducibility: the same seed, belief and simulation budget give the same trees and action,
// for any thread count (each thread has its own generator forked from the seed, its own tree
// and a fixed share of the simulation budget); only deadlines make runs differ.
//
// Ownership and threads: the model is borrowed and must outlive the planner; a Pomcp object is
// not thread-safe (one caller at a time); Plan() itself uses `threads` threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "planner/internal/particle_slots.h"
#include "planner/internal/thread_team.h"
#include "planner/model.h"
#include "planner/observation_table.h"
#include "planner/plan_result.h"
#include "planner/pomcp_options.h"
#include "planner/search_tree.h"
#include "planner/stop_condition.h"
#include "planner/trajectory_store.h"
#include "world/rng.h"

namespace ferret::planner {

template <GenerativeModel M>
class Pomcp {
 public:
  using State = typename M::State;
  using Observation = typename M::Observation;
  using Trajectories = TrajectoryStore<State, Observation>;

  // Precondition: options.Validate() is OK (checked: aborts otherwise, a programming error;
  // callers validate user input first).
  Pomcp(const M& model, const PomcpOptions& options, std::uint64_t seed)
      : model_(&model), options_(options), rng_(seed) {
    const absl::Status valid = options_.Validate();
    if (!valid.ok()) {
      std::fprintf(stderr, "Pomcp: invalid options: %s\n", valid.ToString().c_str());
      std::abort();
    }
    CheckActions(model);
    exploration_ = options_.exploration >= 0.0 ? options_.exploration
                                               : model_->Rewards().max - model_->Rewards().min;
    gamma_ = model_->Discount();
    belief_weight_ =
        options_.belief_distance_weight >= 0.0 ? options_.belief_distance_weight : exploration_;
    workers_.resize(static_cast<std::size_t>(options_.threads));
    const std::size_t per_worker = options_.node_budget / workers_.size();
    for (Worker& w : workers_) {
      w.rng = rng_.Fork();
      w.tree.set_node_budget(per_worker);
      w.tree.Clear();
      w.trajectories.Configure(options_.record_states, options_.trajectory_budget_bytes);
    }
    if (workers_.size() > 1) {
      team_ = std::make_unique<internal::ThreadTeam>(static_cast<int>(workers_.size()) - 1);
    }
  }

  // Points the planner at another model, keeping trees, belief and recorded histories. The
  // new model must keep the old one's action ids and observations meaningful (the object
  // search does when objects are added). `model` is borrowed and must outlive the planner.
  void ReplaceModel(const M& model) {
    CheckActions(model);
    model_ = &model;
  }

  // One history to replay into a tree (GPOMCP, Algorithms 3 and 5): a start state and its
  // steps, possibly extended with new objects, each flagged when the extension's
  // approximation would have changed what it observed.
  struct ReplayStepRecord {
    Observation observation{};
    double reward = 0.0;
    Action action = kNoAction;
    bool in_tree = false;
    bool terminal = false;
    bool approximate = false;
  };
  struct Replay {
    State start;
    std::vector<ReplayStepRecord> steps;
    // The history was kept by a reroot (its first step was below the root when it ran): the
    // root's child it reaches exists only if it went on inside the tree, and gets no particle,
    // as in the tree that reroot left. False: it ran from this root (or is placed as if).
    bool rerooted = false;
  };
  struct RebuildStats {
    std::uint64_t replayed = 0;        // histories replayed into the trees
    std::uint64_t replayed_steps = 0;  // tree steps they added as visits
    std::uint64_t approximate = 0;     // histories with at least one approximate step
    double seconds = 0.0;
  };

  // Rebuilds every thread's tree from `replays[thread]` without simulating: tree steps follow
  // the recorded actions and observations (observation nodes split where they now differ),
  // recorded rewards give the returns (tree and rollout parts), and the root's children get
  // the states after the first step as particles. The histories become the threads' recorded
  // trajectories (when recording), and `belief` the root belief. Needs the model's ReplayStep
  // to rebuild states along the way. Precondition: replays.size() == threads, belief not empty.
  RebuildStats Rebuild(std::span<const State> belief,
                       const std::vector<std::vector<Replay>>& replays) requires HasReplayStep<M> {
    const auto start = std::chrono::steady_clock::now();
    RebuildStats rs;
    belief_.assign(belief.begin(), belief.end());
    inherited_visits_ = 0;
    for (std::size_t t = 0; t < workers_.size(); ++t) {
      Worker& w = workers_[t];
      ClearWorker(w);
      for (const Replay& r : replays[t]) {
        ReplayInto(w, r, &rs);
        if (r.rerooted) w.rerooted = w.trajectories.size();
      }
      inherited_visits_ += w.tree.v(w.tree.root()).visits;
    }
    rs.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return rs;
  }

  // The states of the planner's generators (its own, then one per thread), for snapshots.
  std::vector<Rng::StateWords> GeneratorStates() const {
    std::vector<Rng::StateWords> out{rng_.state()};
    for (const Worker& w : workers_) out.push_back(w.rng.state());
    return out;
  }
  // Precondition: states.size() == threads + 1 (as GeneratorStates returned).
  void SetGeneratorStates(const std::vector<Rng::StateWords>& states) {
    rng_.set_state(states[0]);
    for (std::size_t i = 0; i < workers_.size(); ++i) workers_[i].rng.set_state(states[i + 1]);
  }
  int threads() const { return static_cast<int>(workers_.size()); }

  // Replaces the belief and clears the trees. Precondition: particles is not empty.
  void Reset(std::span<const State> particles) {
    belief_.assign(particles.begin(), particles.end());
    for (Worker& w : workers_) ClearWorker(w);
  }

  const world::PageVector<State>& belief() const { return belief_; }
  const PomcpOptions& options() const { return options_; }
  double exploration() const { return exploration_; }
  // Per-thread internals, for tests and statistics.
  const SearchTree& tree(int thread = 0) const { return workers_[thread].tree; }
  const Trajectories& trajectories(int thread = 0) const { return workers_[thread].trajectories; }
  // How many of trajectories(thread), from the first, a reroot kept (Replay::rerooted): a
  // snapshot's rebuild places them so, for the tree to come out as it is.
  std::size_t rerooted_trajectories(int thread = 0) const { return workers_[thread].rerooted; }
  const ObservationTable<Observation>& observations(int thread = 0) const {
    return workers_[thread].observations;
  }
  const internal::ParticleSlots<State>& particle_slots(int thread = 0) const {
    return workers_[thread].particle_slots;
  }

  // Searches from the current belief until `stop` says so and returns the greedy action.
  // Precondition: Reset() was called with a non-empty belief.
  PlanResult Plan(const StopCondition& stop) {
    const auto start = std::chrono::steady_clock::now();
    const std::size_t nodes_before = TotalNodes();
    for (Worker& w : workers_) {
      w.simulations = 0;
      w.search_seconds = 0.0;
      w.max_depth = 0;
      w.termination = Termination::kSimulations;
      w.tree.clear_budget_flag();
    }
    // Each thread gets its own share of the simulation budget, so that a budget of simulations
    // gives the same trees whatever the scheduling.
    std::vector<StopCondition> stops(workers_.size(), stop);
    // A commitment fixes one thread's count (stop_condition.h); with several, none is made.
    if (workers_.size() > 1) {
      for (StopCondition& s : stops) s.ClearCommitment();
    }
    if (stop.max_simulations() != StopCondition::kUnlimited) {
      const std::uint64_t t = workers_.size();
      for (std::uint64_t i = 0; i < t; ++i) {
        stops[i].SetMaxSimulations(stop.max_simulations() / t +
                                   (i < stop.max_simulations() % t ? 1 : 0));
      }
    }
    if (team_ != nullptr) {
      team_->Run([this, &stops](std::size_t i) { Search(workers_[i], stops[i]); });
    } else {
      Search(workers_[0], stops[0]);
    }
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    PlanResult result;
    PlanStats& st = result.stats;
    st.threads = static_cast<int>(workers_.size());
    st.elapsed_seconds = elapsed;
    st.termination = workers_[0].termination;
    for (Worker& w : workers_) {
      st.simulations += w.simulations;
      st.thread_search_seconds += w.search_seconds;
      st.max_depth = std::max(st.max_depth, w.max_depth);
      st.rollout_cut = st.rollout_cut || w.rollout_cut;
      st.node_budget_reached = st.node_budget_reached || w.tree.budget_reached();
      st.trajectories += w.trajectories.size();
      st.trajectory_bytes += w.trajectories.MemoryBytes();
      st.trajectory_budget_reached =
          st.trajectory_budget_reached || w.trajectories.budget_reached();
      if (w.termination == Termination::kNoActions) st.termination = Termination::kNoActions;
    }
    st.inherited_visits = inherited_visits_;
    st.tree_nodes = TotalNodes();
    if (elapsed > 0) {
      st.simulations_per_second = static_cast<double>(st.simulations) / elapsed;
      st.nodes_per_second = static_cast<double>(st.tree_nodes - nodes_before) / elapsed;
    }
    if (st.node_budget_reached && st.termination == Termination::kSimulations &&
        stop.max_simulations() == StopCondition::kUnlimited) {
      st.termination = Termination::kNodeBudget;
    }
    MergeRoot(&result);
    if (options_.greedy_values) {
      result.greedy = GreedyRootValues(static_cast<std::uint32_t>(options_.greedy_min_visits));
    }
    return result;
  }

  // Exploration-free values of the root actions. Below the root, every belief node's mixture
  // of its actions is replaced by the best of them (recursively, for nodes with at least
  // `min_visits` visits): UCB's Monte Carlo mean includes the returns of the exploratory
  // actions below, this does not, so it estimates the value of acting greedily in the tree.
  // At the root, each action is evaluated on the root particles themselves (one model step
  // each: the immediate reward in expectation over the belief, then the greedy value of the
  // child the step reaches), so that an action UCB rightly rarely tries, such as a terminal
  // one, still gets an accurate value. Merged over threads by visits. Costs one pass over the
  // trees and one step per particle and root action; the planner's generators are untouched.
  std::vector<ActionValue> GreedyRootValues(std::uint32_t min_visits = 100) const {
    std::vector<ActionValue> merged;
    for (const Worker& w : workers_) {
      const VNode& root = w.tree.v(w.tree.root());
      for (std::uint32_t i = 0; i < root.num_q; ++i) {
        const QNode& qn = w.tree.q(root.first_q + i);
        Accumulate(merged, qn.action, qn.visits, BeliefQ(w, root.first_q + i, min_visits));
      }
    }
    return merged;
  }

  // Moves the belief on after the real `action` gave `observation`: new particles, and the
  // matching subtree as the new root (or a fresh tree). Returns FAILED_PRECONDITION, keeping
  // the belief and tree unchanged, when no particle consistent with the observation could be
  // found (the observation is impossible under the model and belief).
  absl::Status Update(Action action, const Observation& observation, UpdateStats* stats) {
    UpdateStats local;
    UpdateStats& us = stats != nullptr ? *stats : local;
    us = UpdateStats{};
    const auto target = static_cast<std::size_t>(options_.particles);

    // 1. Particles stored at the matching child of every thread's root.
    // Filled in the previous belief's spare buffer: a fresh one would be mapped and faulted in
    // at every update.
    world::PageVector<State> next = std::move(spare_belief_);
    next.clear();
    const std::vector<NodeId> matching = MatchingChildren(action, observation);
    for (std::size_t i = 0; i < workers_.size(); ++i) {
      Worker& w = workers_[i];
      const NodeId c = matching[i];
      if (c == kNoNode) continue;
      const std::int32_t slot = w.tree.v(c).particle_slot;
      if (slot < 0) continue;
      w.particle_slots.ForEach(slot, [&next](const State& s) { next.push_back(s); });
    }
    if (next.size() > target) {
      // Keep a uniform random subset.
      for (std::size_t i = 0; i < target; ++i) {
        const std::size_t j = i + rng_.UniformInt(static_cast<std::uint32_t>(next.size() - i));
        std::swap(next[i], next[j]);
      }
      next.resize(target);
    }
    us.from_tree = static_cast<int>(next.size());
    us.depleted = next.size() < target;

    // 2. Rejection sampling from the previous belief.
    if (next.size() < target && options_.rejection_attempts_per_particle > 0 && !belief_.empty()) {
      const std::uint64_t max_attempts =
          static_cast<std::uint64_t>(target - next.size()) *
          static_cast<std::uint64_t>(options_.rejection_attempts_per_particle);
      const auto n = static_cast<std::uint32_t>(belief_.size());
      for (std::uint64_t k = 0; k < max_attempts && next.size() < target; ++k) {
        State s = belief_[rng_.UniformInt(n)];
        const auto out = model_->Step(s, action, rng_);
        ++us.rejection_attempts;
        if (!out.terminal && out.observation == observation) {
          next.push_back(std::move(s));
          ++us.from_rejection;
        }
      }
    }

    // 3. The model's local transformations of the particles found so far.
    if constexpr (HasReinvigoration<M>) {
      if (!next.empty() && next.size() < target) {
        const std::size_t base = next.size();
        const std::uint64_t max_attempts = static_cast<std::uint64_t>(target - base) * 4;
        for (std::uint64_t k = 0; k < max_attempts && next.size() < target; ++k) {
          State s = next[rng_.UniformInt(static_cast<std::uint32_t>(base))];
          if (model_->Reinvigorate(s, action, observation, rng_)) {
            next.push_back(std::move(s));
            ++us.from_reinvigoration;
          }
        }
      }
    }

    if (next.empty()) {
      spare_belief_ = std::move(next);
      return absl::FailedPreconditionError(
          "belief depleted: no particle is consistent with the observation after action " +
          std::to_string(action));
    }

    AdvanceTrees(action, observation, matching);
    us.inherited_visits = inherited_visits_;
    spare_belief_ = std::move(belief_);
    belief_ = std::move(next);
    us.particles = static_cast<int>(belief_.size());
    return absl::OkStatus();
  }

  // The tree part of Update alone, for callers that update the belief themselves: the child of
  // (action, observation) becomes every thread's root (or the trees are cleared), and recorded
  // histories are cut to those that went through it. Returns the visits kept, all threads.
  std::uint64_t AdvanceTree(Action action, const Observation& observation) {
    AdvanceTrees(action, observation, MatchingChildren(action, observation));
    return inherited_visits_;
  }

  // Replaces the root belief, keeping the trees. Precondition: particles is not empty.
  void SetBelief(std::span<const State> particles) {
    belief_.assign(particles.begin(), particles.end());
  }

 private:
  // Rollout steps between two checks of MustAbandon (one clock read each).
  static constexpr int kRolloutCheckSteps = 64;

  // A model with more actions than a tree holds is a programming error (the models bound
  // theirs far below: the object search by kMaxObjects and the workspace's limits).
  static void CheckActions(const M& model) {
    if (model.NumActions() > SearchTree::kMaxActions) {
      std::fprintf(stderr, "Pomcp: the model has %d actions, a search tree holds at most %d\n",
                   static_cast<int>(model.NumActions()), SearchTree::kMaxActions);
      std::abort();
    }
  }

  // Per thread, the child of the root reached by (action, observation), or kNoNode.
  std::vector<NodeId> MatchingChildren(Action action, const Observation& observation) const {
    std::vector<NodeId> matching(workers_.size(), kNoNode);
    for (std::size_t i = 0; i < workers_.size(); ++i) {
      const Worker& w = workers_[i];
      const std::int64_t q = w.tree.FindAction(w.tree.root(), action);
      ObservationId oid;
      if (q < 0 || !w.observations.Find(observation, &oid)) continue;
      matching[i] = w.tree.FindChild(static_cast<std::uint32_t>(q), oid);
    }
    return matching;
  }

  void AdvanceTrees(Action action, const Observation& observation,
                    const std::vector<NodeId>& matching) {
    inherited_visits_ = 0;
    for (std::size_t i = 0; i < workers_.size(); ++i) {
      Worker& w = workers_[i];
      if (options_.reuse_tree && matching[i] != kNoNode) {
        std::vector<ObservationId> old_ids;
        w.tree.Reroot(matching[i], &old_ids);
        w.observations.Renumber(old_ids);
        inherited_visits_ += w.tree.v(w.tree.root()).visits;
      } else {
        w.tree.Clear();
        w.observations.clear();
      }
      w.particle_slots.clear();
      w.rerooted = 0;
      if (options_.record_trajectories) {
        const auto equal = [](const Observation& a, const Observation& b) { return a == b; };
        if constexpr (HasReplayStep<M>) {
          w.trajectories.KeepMatching(action, observation, equal,
                                      [this](State& s, const typename Trajectories::Step& first) {
                                        model_->ReplayStep(s, first.action, first.observation);
                                        return true;
                                      });
        } else {
          // Without ReplayStep the new start state is known only from recorded states.
          w.trajectories.KeepMatching(
              action, observation, equal,
              [](State&, const typename Trajectories::Step&) { return false; });
        }
        w.rerooted = w.trajectories.size();
      }
    }
  }

  // Aligned so that two threads' hot counters never share a cache line.
  struct alignas(128) Worker {
    SearchTree tree;
    ObservationTable<Observation> observations;
    internal::ParticleSlots<State> particle_slots;
    Trajectories trajectories;
    Rng rng;
    std::uint64_t simulations = 0;
    double search_seconds = 0.0;  // the last Search's
    int max_depth = 0;
    Termination termination = Termination::kSimulations;
    bool rollout_cut = false;             // a rollout of this plan ended at MustAbandon
    std::size_t rerooted = 0;             // rerooted_trajectories()
    const StopCondition* stop = nullptr;  // the running search's, for checks inside rollouts
    char padding[128] = {};               // keeps the next worker's first fields off these lines
  };

  void ClearWorker(Worker& w) {
    w.tree.Clear();
    w.observations.clear();
    w.particle_slots.clear();
    w.trajectories.Clear();
    w.rerooted = 0;
    inherited_visits_ = 0;
  }

  void ReplayInto(Worker& w, const Replay& r, RebuildStats* rs) requires HasReplayStep<M> {
    const std::size_t n = r.steps.size();
    if (n == 0) return;
    // Returns from every step (Algorithm 5), computed as Simulate and Rollout compute them so
    // that a rebuilt tree matches the original bit for bit: the rollout part summed forwards,
    // the tree part backwards. And whether any step from there on is approximate.
    std::size_t boundary = 0;
    while (boundary < n && r.steps[boundary].in_tree) ++boundary;
    double rollout = 0.0, discount_rel = 1.0;
    for (std::size_t j = boundary; j < n; ++j) {
      rollout += discount_rel * r.steps[j].reward;
      if (r.steps[j].terminal) break;
      discount_rel *= gamma_;
    }
    std::vector<double> returns(n + 1, 0.0);
    std::vector<char> approximate(n + 1, 0);
    returns[boundary] = rollout;
    for (std::size_t j = boundary; j-- > 0;) {
      returns[j] = r.steps[j].reward + (r.steps[j].terminal ? 0.0 : gamma_ * returns[j + 1]);
    }
    for (std::size_t j = n; j-- > 0;) {
      approximate[j] = static_cast<char>(r.steps[j].approximate || approximate[j + 1]);
    }
    ++rs->replayed;
    rs->approximate += approximate[0] ? 1 : 0;
    if (options_.record_trajectories && w.trajectories.Begin(r.start)) {
      State t = r.start;
      for (const ReplayStepRecord& st : r.steps) {
        if (w.trajectories.records_states()) model_->ReplayStep(t, st.action, st.observation);
        w.trajectories.Add(
            {st.observation, st.reward, st.action, st.in_tree, st.terminal, st.approximate}, t);
      }
      w.trajectories.End();
    }
    State s = r.start;
    NodeId v = w.tree.root();
    for (std::size_t j = 0; j < n && r.steps[j].in_tree; ++j) {
      const ReplayStepRecord& st = r.steps[j];
      if (w.tree.v(v).num_q == 0 && !ExpandNode(w, v, s)) break;
      const std::int64_t q = w.tree.FindAction(v, st.action);
      if (q < 0) break;  // not legal any more: the rest cannot be placed
      {
        QNode& qn = w.tree.q(static_cast<std::uint32_t>(q));
        ++qn.visits;
        qn.value += (returns[j] - qn.value) / static_cast<double>(qn.visits);
        qn.approximate += approximate[j] ? 1u : 0u;
        ++w.tree.v(v).visits;
      }
      ++rs->replayed_steps;
      model_->ReplayStep(s, st.action, st.observation);
      if (st.terminal) break;
      // As Simulate: the root's children always exist; deeper (and for a history a reroot
      // kept), a child exists when the history went on inside the tree.
      const bool at_root = j == 0 && !r.rerooted;
      const bool continues = j + 1 < n && r.steps[j + 1].in_tree;
      if (!at_root && !continues) break;
      const ObservationId oid = w.observations.Intern(st.observation);
      NodeId c = w.tree.FindChild(static_cast<std::uint32_t>(q), oid);
      if (c == kNoNode) c = w.tree.AddChild(static_cast<std::uint32_t>(q), oid);
      if (c == kNoNode) break;
      if (at_root) StoreParticle(w, c, s);
      v = c;
    }
  }

  std::size_t TotalNodes() const {
    std::size_t n = 0;
    for (const Worker& w : workers_) n += w.tree.num_nodes();
    return n;
  }

  void Search(Worker& w, const StopCondition& stop) {
    const auto n = static_cast<std::uint32_t>(belief_.size());
    const bool record = options_.record_trajectories;
    const auto start = std::chrono::steady_clock::now();
    w.stop = &stop;
    w.rollout_cut = false;
    while (!stop.ShouldStop(w.simulations, &w.termination)) {
      const std::uint32_t particle = w.rng.UniformInt(n);
      State s = belief_[particle];
      const bool recording = record && w.trajectories.Begin(s, particle);
      Simulate(w, s, w.tree.root(), 0, recording);
      if (recording) w.trajectories.End();
      ++w.simulations;
      if (w.tree.v(w.tree.root()).num_q == 0) {
        // The root could not be expanded: no legal action, or no budget for one node.
        w.termination = Termination::kNoActions;
        break;
      }
    }
    w.stop = nullptr;
    w.search_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  bool ExpandNode(Worker& w, NodeId v, const State& s) {
    ActionList legal;
    if constexpr (HasRootLegalActions<M>) {
      if (v == w.tree.root()) {
        model_->RootLegalActions(s, legal);
      } else {
        model_->LegalActions(s, legal);
      }
    } else {
      model_->LegalActions(s, legal);
    }
    if (legal.empty()) return false;
    ActionList preferred;
    if (options_.tree_knowledge == Knowledge::kPreferred) model_->PreferredActions(s, preferred);
    return w.tree.Expand(v, legal, preferred, options_.smart_tree_count, options_.smart_tree_value);
  }

  std::uint32_t SelectUcb(Worker& w, NodeId v) {
    const VNode& vn = w.tree.v(v);
    const std::uint32_t first = vn.first_q;
    const std::uint32_t count = vn.num_q;
    // Unvisited actions first, starting the scan at a random offset so that ties are broken
    // at random.
    if (vn.visits < count * 2) {
      const std::uint32_t offset = w.rng.UniformInt(count);
      for (std::uint32_t k = 0; k < count; ++k) {
        std::uint32_t i = offset + k;
        if (i >= count) i -= count;
        if (w.tree.q(first + i).visits == 0) return first + i;
      }
    }
    const double log_n = std::log(static_cast<double>(std::max<std::uint32_t>(vn.visits, 1)));
    double best = -std::numeric_limits<double>::infinity();
    std::uint32_t best_q = first;
    for (std::uint32_t i = 0; i < count; ++i) {
      const QNode& qn = w.tree.q(first + i);
      if (qn.visits == 0) return first + i;
      double score = qn.value + exploration_ * std::sqrt(log_n / static_cast<double>(qn.visits));
      if (qn.approximate > 0) {
        score +=
            belief_weight_ * static_cast<double>(qn.approximate) / static_cast<double>(qn.visits);
      }
      if (score > best) {
        best = score;
        best_q = first + i;
      }
    }
    return best_q;
  }

  double Simulate(Worker& w, State& s, NodeId v, int depth, bool recording) {
    if (depth >= options_.max_depth) return 0.0;
    w.max_depth = std::max(w.max_depth, depth);
    if (w.tree.v(v).num_q == 0 && !ExpandNode(w, v, s)) {
      return Rollout(w, s, depth, recording);
    }
    const std::uint32_t q = SelectUcb(w, v);
    const Action a = w.tree.q(q).action;
    auto out = model_->Step(s, a, w.rng);
    if (recording) {
      w.trajectories.Add({out.observation, out.reward, a, true, out.terminal}, s);
    }
    double ret = out.reward;
    if (!out.terminal) {
      const ObservationId oid = w.observations.Intern(out.observation);
      NodeId c = w.tree.FindChild(q, oid);
      if (c == kNoNode &&
          (depth == 0 || w.tree.q(q).visits >= static_cast<std::uint32_t>(options_.expand_count))) {
        c = w.tree.AddChild(q, oid);
      }
      if (depth == 0 && c != kNoNode) StoreParticle(w, c, s);
      ret += gamma_ * (c != kNoNode ? Simulate(w, s, c, depth + 1, recording)
                                    : Rollout(w, s, depth + 1, recording));
    }
    QNode& qn = w.tree.q(q);  // re-fetched: the recursion may have grown the vectors
    ++qn.visits;
    qn.value += (ret - qn.value) / static_cast<double>(qn.visits);
    ++w.tree.v(v).visits;
    return ret;
  }

  double Rollout(Worker& w, State& s, int depth, bool recording) {
    const bool preferred = options_.rollout_knowledge == Knowledge::kPreferred;
    const int last = std::min(options_.rollout_max_depth, options_.max_depth - 1);
    double discount_abs = std::pow(gamma_, depth);  // gamma^j, j counted from the root
    double discount_rel = 1.0;
    double total = 0.0;
    Observation last_observation{};
    Action last_action = kNoAction;
    int steps = 0;
    for (int j = depth; j <= last; ++j) {
      if (discount_abs < options_.rollout_min_discount) break;
      // Long rollouts end with their search (stop_condition.h, MustAbandon): the value so
      // far, as a rollout cut by its depth limit.
      if (steps % kRolloutCheckSteps == kRolloutCheckSteps - 1 && w.stop != nullptr &&
          w.stop->MustAbandon()) {
        w.rollout_cut = true;
        break;
      }
      const Action a = model_->RolloutAction(s, w.rng, preferred);
      const auto out = model_->Step(s, a, w.rng);
      if (recording && !options_.compact_rollouts) {
        w.trajectories.Add({out.observation, out.reward, a, false, out.terminal}, s);
      }
      total += discount_rel * out.reward;
      last_observation = out.observation;
      last_action = a;
      ++steps;
      if (out.terminal) break;
      discount_rel *= gamma_;
      discount_abs *= gamma_;
    }
    if (recording && options_.compact_rollouts && steps > 0) {
      // Terminal, so that a replay sums it once with weight 1: the same double as `total`.
      w.trajectories.Add({last_observation, total, last_action, false, true}, s);
    }
    return total;
  }

  void StoreParticle(Worker& w, NodeId c, const State& s) {
    if (options_.max_particles_per_node == 0) return;
    std::int32_t slot = w.tree.v(c).particle_slot;
    if (slot < 0) {
      slot = w.particle_slots.NewSlot();
      w.tree.v(c).particle_slot = slot;
    }
    w.particle_slots.Add(slot, s, static_cast<std::size_t>(options_.max_particles_per_node));
  }

  // Adds one thread's (visits, value) of `action` to the merged list: visits add up, values
  // average by visits.
  static void Accumulate(std::vector<ActionValue>& merged, Action action, std::uint64_t visits,
                         double value) {
    auto it = std::find_if(merged.begin(), merged.end(),
                           [&](const ActionValue& m) { return m.action == action; });
    if (it == merged.end()) {
      merged.push_back({action, 0, 0.0});
      it = merged.end() - 1;
    }
    const std::uint64_t total = it->visits + visits;
    if (total > 0) {
      it->value =
          (it->value * static_cast<double>(it->visits) + value * static_cast<double>(visits)) /
          static_cast<double>(total);
    }
    it->visits = total;
  }

  // The visit-weighted mean of a belief node's action values: its Monte Carlo value.
  static double MixedValue(const SearchTree& tree, const VNode& vn) {
    double sum = 0.0;
    std::uint64_t n = 0;
    for (std::uint32_t i = 0; i < vn.num_q; ++i) {
      const QNode& qn = tree.q(vn.first_q + i);
      sum += qn.value * qn.visits;
      n += qn.visits;
    }
    return n > 0 ? sum / static_cast<double>(n) : 0.0;
  }

  double GreedyV(const SearchTree& tree, NodeId v, std::uint32_t min_visits) const {
    const VNode& vn = tree.v(v);
    double best = -std::numeric_limits<double>::infinity();
    for (std::uint32_t i = 0; i < vn.num_q; ++i) {
      if (tree.q(vn.first_q + i).visits == 0) continue;
      best = std::max(best, GreedyQ(tree, vn.first_q + i, min_visits));
    }
    return best;
  }

  // A root action's value on the belief: for each particle, the step's reward plus gamma times
  // the greedy value of the child it reaches (the child's Monte Carlo mixture when it has
  // fewer than `min_visits` visits; the action's own Monte Carlo continuation when the step
  // reaches no child).
  double BeliefQ(const Worker& w, std::uint32_t q, std::uint32_t min_visits) const {
    const QNode& qn = w.tree.q(q);
    if (belief_.empty()) return GreedyQ(w.tree, q, min_visits);
    Rng rng(0x9E3779B97F4A7C15ULL ^ (static_cast<std::uint64_t>(q) << 20) ^ qn.visits);
    // The action's Monte Carlo continuation, from its value and the particles' mean reward.
    double reward_sum = 0.0;
    std::vector<StepOutcome<Observation>> outcomes;
    outcomes.reserve(belief_.size());
    for (const State& p : belief_) {
      State s = p;
      outcomes.push_back(model_->Step(s, qn.action, rng));
      reward_sum += outcomes.back().reward;
    }
    const double n = static_cast<double>(belief_.size());
    const double fallback = (GreedyQ(w.tree, q, min_visits) - reward_sum / n) / gamma_;
    double total = 0.0;
    for (const StepOutcome<Observation>& out : outcomes) {
      total += out.reward;
      if (out.terminal) continue;
      double next = fallback;
      ObservationId oid;
      if (w.observations.Find(out.observation, &oid)) {
        const NodeId c = w.tree.FindChild(q, oid);
        if (c != kNoNode && w.tree.v(c).num_q > 0) {
          next = w.tree.v(c).visits >= min_visits ? GreedyV(w.tree, c, min_visits)
                                                  : MixedValue(w.tree, w.tree.v(c));
        }
      }
      total += gamma_ * next;
    }
    return total / n;
  }

  // Q(q) with each child's Monte Carlo value swapped for its greedy value:
  // Q + gamma * sum_c n_c / n_q * (V_greedy(c) - V_mc(c)).
  double GreedyQ(const SearchTree& tree, std::uint32_t q, std::uint32_t min_visits) const {
    const QNode& qn = tree.q(q);
    if (qn.visits == 0) return qn.value;
    double correction = 0.0;
    for (NodeId c = qn.first_child; c != kNoNode; c = tree.v(c).next_sibling) {
      const VNode& cn = tree.v(c);
      if (cn.visits < min_visits || cn.num_q == 0) continue;
      correction +=
          static_cast<double>(cn.visits) * (GreedyV(tree, c, min_visits) - MixedValue(tree, cn));
    }
    return qn.value + gamma_ * correction / static_cast<double>(qn.visits);
  }

  // Merges the root actions of all threads by action and picks the greedy one (highest mean
  // value among visited actions; ties: the first in the tree's order).
  void MergeRoot(PlanResult* result) {
    std::vector<ActionValue>& merged = result->root;
    for (Worker& w : workers_) {
      const VNode& root = w.tree.v(w.tree.root());
      for (std::uint32_t i = 0; i < root.num_q; ++i) {
        const QNode& qn = w.tree.q(root.first_q + i);
        Accumulate(merged, qn.action, qn.visits, qn.value);
      }
    }
    double best = -std::numeric_limits<double>::infinity();
    for (const ActionValue& m : merged) {
      if (m.visits > 0 && m.value > best) {
        best = m.value;
        result->action = m.action;
      }
    }
    if (result->action == kNoAction && !merged.empty()) result->action = merged.front().action;
    result->stats.expected_value = best == -std::numeric_limits<double>::infinity() ? 0.0 : best;
  }

  const M* model_;
  PomcpOptions options_;
  Rng rng_;
  double exploration_ = 1.0;
  double gamma_ = 0.95;
  double belief_weight_ = 0.0;
  // The root particles; mapped apart from malloc's heaps once large (page_allocator.h), and
  // assigned in place from one step to the next.
  world::PageVector<State> belief_;
  world::PageVector<State> spare_belief_;  // Update's buffer for the next belief
  std::vector<Worker> workers_;
  std::unique_ptr<internal::ThreadTeam> team_;  // the helpers of a search with threads > 1
  std::uint64_t inherited_visits_ = 0;
};

}  // namespace ferret::planner
