// SearchSession: the real-world loop of the GPOMCP appendix (Algorithm 1) for one search, with
// no transport: a measurement in, the next action out.
//
// Each Step(measurement):
//  1. checks the measurement (INVALID_ARGUMENT, nothing changed, when it is malformed);
//  2. associates the measured objects with the known ones (the robot's track id when given,
//     else the nearest known centre within `association_distance`); the others are new and
//     get the next object ids; a known object keeps its first box, so that the model's
//     geometry (and with it the tree's observations) stays fixed, while the actions name the
//     object by its latest box (a tracked object seen more fully, or partly taken away, has
//     moved its centre; the robot acts where it is now). Only a first box that was a slab
//     (`refresh_slabs_up_to`) gives way to a thicker latest box, and only when new objects
//     rebuild the model anyway: a sliver's box hides nothing behind it and holds no target,
//     and it would stay so for the whole search. A session holds at most
//     kMaxObjects objects, removed ones included: when the new ones do not fit, the removed
//     ones (taken away, or tracks perception found to be parts of others) are dropped, the
//     others renumbered and the tree started afresh; beyond that the new objects with the
//     highest detection scores are kept and the rest left out of the step, never an error;
//  3. updates the grid world of the guessed target from the view;
//  4. moves the tree to the child of (executed action, observation of the known objects). The
//     observation is the model's predicted octant masks for the real configuration with the
//     measured detections (the measured masks only say whether an object was seen), so that
//     it is one the tree can contain;
//  5. updates what every particle shares, the history-determined part of the state (the
//     configuration, the removals, the octant log-odds), and the exact posterior over which
//     object is the target: the hidden variables are independent given the history, so the
//     belief over them is kept in closed form rather than by weighting particles (no particle
//     depletion): P(target = j) is proportional to the grid world's mass under object j when
//     it was first seen times the likelihood ratio of its detections since, and "not among the
//     detected objects" keeps the rest of the mass;
//  6. draws the particles: the target from that posterior, each object's move-ability from
//     r_move (re-drawn every step, as the appendix does), the guessed object from the grid
//     world (log-odds reset);
//  7. when new objects were detected, by the planner's variant (planner_variant.h):
//       replays_on_growth (gpomcp, gpomcp_ucb1): the recorded histories through the new root
//         are extended with the new objects (their move-ability drawn, the target moving to
//         one of them with the posterior's odds; old objects occlude the new ones, not the
//         reverse; steps whose old observations the new objects would have changed are marked
//         approximate) and the tree is rebuilt from them (Algorithms 2, 3, 5);
//       otherwise (pomcp_f, pomcp): the tree restarts from scratch;
//  8. plans within the stop condition and returns the action with statistics; after
//     `avoid_revisits_after` steps in a row that changed no probability (no new object, no
//     successful removal, no P(target) moving by 0.01), an action that would move the robot
//     back to a configuration it stood in during those steps is replaced by the root's best
//     other action. The model takes every view as a fresh draw of the detector, but a real
//     detector answers the same view of an unchanged scene the same way: without this the
//     tree keeps paying to look again, and the robot shuttles between a few configurations
//     until the step limit.
// The first Step has no executed action: it only sets up the belief from what is seen.
//
// Thread-safety: none (one Step at a time); Step itself uses PomcpOptions::threads threads.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "planner/object_search/grid_world.h"
#include "planner/object_search/object_search_model.h"
#include "planner/object_search/planner_variant.h"
#include "planner/object_search/world_types.h"
#include "planner/pomcp.h"
#include "world/page_allocator.h"

namespace ferret::planner::object_search {

struct TrackedObject {
  std::uint64_t id = 0;  // session object id, from 1, never reused
  std::uint64_t track_id = 0;
  Box box;         // the first measured box: the model's geometry
  Box latest_box;  // the latest measured box: where the robot finds the object to act on it
  double moveability = 0.0;  // r_move as last measured
  int failed_removals = 0;   // real removals of it that failed
  int times_seen = 0;
  bool removed = false;
  double prior = 0.0;                 // P(target) when first seen: the grid world's mass under it
  double log_likelihood_ratio = 0.0;  // of its detections since: log P(d | target) / P(d | not)

  // What the session believes of its move-ability: the measured r_move times `discount`
  // (ModelOptions::failed_removal_discount) per failed removal.
  double BelievedMoveability(double discount) const {
    return moveability * std::pow(discount, failed_removals);
  }
};

struct SessionOptions {
  PlannerKind planner = PlannerKind::kGpomcp;
  PomcpOptions pomcp = DefaultPomcpOptions();
  ModelOptions model;
  GridWorldOptions grid;
  double association_distance = 0.06;  // metres between box centres
  int max_steps = 50;
  // Validate() refuses a grid resolution at or above the target's smallest x/y size (appendix H:
  // it measurably fails); ablations that want to show it set this.
  bool allow_coarse_grid = false;
  // >= 0: steps in a row that changed no probability after which the session does not move
  // back to a configuration it stood in during them (see Step, 8.); 0 never avoids one (the
  // paper's loop, right for a detector that draws afresh at every view).
  int avoid_revisits_after = 0;
  // Metres: a known object whose first box is at most this thin on its thinnest side (a face
  // seen edge-on, the sliver of an object showing beside its occluder) takes its latest box as
  // its geometry when the model grows anyway, if that box is at least 1 cm thicker (see Step,
  // 2.). 0 keeps every first box.
  double refresh_slabs_up_to = 0.025;

  static PomcpOptions DefaultPomcpOptions();
  absl::Status Validate() const;
};

// The action chosen, decoded for the robot.
struct ActionChoice {
  Action action = kNoAction;
  ObjectSearchModel::Kind kind = ObjectSearchModel::Kind::kMoveBase;
  int index = 0;                // pose, preset or level index; object index for remove/declare
  std::uint64_t object_id = 0;  // for remove / declare
  bool done = false;            // a declaration, or the step limit

  bool IsMove() const {
    return action != kNoAction && (kind == ObjectSearchModel::Kind::kMoveBase ||
                                   kind == ObjectSearchModel::Kind::kMoveHead ||
                                   kind == ObjectSearchModel::Kind::kMoveLift);
  }
  // The configuration the robot stands in after this action from `c` (`c` itself for anything
  // but a move).
  Configuration After(Configuration c) const;
};

struct SessionStep {
  ActionChoice action;
  PlanStats plan;
  int new_objects = 0;
  // New objects of the measurement left out because the session holds kMaxObjects already
  // (those least likely to be the target; see Step).
  int left_out_objects = 0;
  int particles = 0;
  double best_target_probability = 0.0;  // the highest P(target = j) over the known objects
  std::uint64_t kept_visits = 0;         // root visits of the subtree kept after the real step
  std::uint64_t inherited_visits = 0;    // root visits the planning starts from (after a rebuild)
  std::uint64_t replayed = 0;            // histories replayed into the tree (GPOMCP)
  std::uint64_t replayed_approximate = 0;
  double replay_seconds = 0.0;
  double update_seconds = 0.0;  // association, grid, particles, growth (without replay)
  int quiet_steps = 0;          // steps in a row, this one included, that changed nothing
  // The planner's choice would have moved back to a configuration of those steps, and
  // `action` is the root's best other action (SessionOptions::avoid_revisits_after; then
  // plan.expected_value is that action's value).
  bool avoided_revisit = false;
};

class SearchSession {
 public:
  using Planner = Pomcp<ObjectSearchModel>;

  // The workspace is copied. INVALID_ARGUMENT for invalid options or workspace.
  static absl::StatusOr<std::unique_ptr<SearchSession>> Create(const Workspace& workspace,
                                                               const SessionOptions& options,
                                                               std::uint64_t seed);

  // See the file comment. FAILED_PRECONDITION once the session is done.
  absl::StatusOr<SessionStep> Step(const Measurement& measurement, const StopCondition& stop);

  // The robot executes `kind`/`index` instead of the action the last Step returned (an
  // operator's override): the next Step follows the tree along it. `index` is the pose, preset
  // or level index for moves and the object's position in objects() for remove/declare; a
  // declaration ends the search, and a move replacing a declaration un-ends it (unless the
  // step limit is reached). INVALID_ARGUMENT for an index out of range or a removed object,
  // FAILED_PRECONDITION before the first Step. Returns the decoded action.
  absl::StatusOr<ActionChoice> OverrideLastAction(ObjectSearchModel::Kind kind, int index);

  // The whole session as bytes: objects, grid world, shared knowledge, particles, generator
  // states and the recorded histories from which Restore rebuilds the search trees exactly.
  std::string Snapshot() const;
  // The same bytes, handed to `sink` in pieces as they are written (for compressing a large
  // snapshot without holding it in memory).
  void Snapshot(const std::function<void(std::string_view)>& sink) const;
  // The session Snapshot() saw: for the same next measurement and budget in simulations it
  // returns the same action with the same statistics. `workspace`, `options` and `seed` must be
  // those the session was created with. INVALID_ARGUMENT for bytes that are not a snapshot of
  // such a session.
  static absl::StatusOr<std::unique_ptr<SearchSession>> Restore(const Workspace& workspace,
                                                                const SessionOptions& options,
                                                                std::uint64_t seed,
                                                                std::string_view bytes);

  const Workspace& workspace() const { return workspace_; }
  const SessionOptions& options() const { return options_; }
  const std::vector<TrackedObject>& objects() const { return objects_; }
  const GridWorld& grid() const { return *grid_; }
  // The robot's configuration at the last measurement (the initial one before the first).
  const Configuration& configuration() const { return config_; }
  // "move_base front", "move_head left", "move_lift high", "remove object 3", "declare object 4".
  std::string ActionName(const ActionChoice& a) const;
  // P(target = j) for each known object (same order as objects()), from the closed-form
  // posterior described above; the rest is "not among the detected objects".
  std::vector<double> TargetProbabilities() const;
  int steps() const { return steps_; }
  bool done() const { return done_; }
  // The search trees and histories, read-only (tests and statistics). Valid until the next
  // Step, Restore or destruction.
  const Planner& planner() const { return *planner_; }

 private:
  SearchSession(const Workspace& workspace, const SessionOptions& options, std::uint64_t seed);

  absl::Status CheckMeasurement(const Measurement& m) const;
  // Indices into objects_ per measured object (new objects appended).
  std::vector<int> Associate(const Measurement& m, int* new_count);
  absl::Status RebuildModel();
  // The same from the objects as the model is to see them (Restore: the model a snapshot's
  // session had, which may date from a step before the objects' last measurement).
  absl::Status RebuildModel(std::vector<KnownObject> known);
  // Step 2.'s slab refresh, before RebuildModel.
  void RefreshSlabs();
  // Drops the removed objects, renumbering the others (in order) in objects_, knowledge_ and
  // `assoc` (a measurement associated with a dropped object becomes `left_out`).
  void DropRemovedObjects(std::vector<int>& assoc, int left_out);
  // Unnormalised posterior weights: [objects..., not among them].
  std::vector<double> PosteriorWeights() const;
  void DrawParticles(const std::vector<double>& weights);
  // Adds the new objects [first_new, n) to a state of the previous model at the new root.
  void ExtendState(SearchState& s, int first_new, const SearchObservation& seen_new,
                   const std::vector<double>& weights, Rng& rng) const;
  std::vector<std::vector<Planner::Replay>> ExtendHistories(int first_new,
                                                            const SearchObservation& seen_new,
                                                            const std::vector<double>& weights);
  SearchState Representative() const;
  // Per object, the index of the measured object associated with it, or -1.
  std::vector<int> MeasuredIndex(const std::vector<int>& assoc) const;
  // The observation of objects [first, last) as the model's tree sees it: the model's masks
  // from the real configuration, a detection where the detector hit an object the model sees
  // well enough to judge.
  SearchObservation RealObservation(const ObjectSearchModel& model, const SearchState& rep,
                                    const Measurement& m, const std::vector<int>& assoc, int first,
                                    int last) const;
  // ... and as the belief takes it, where the measurement's own visible octants overrule the
  // model's boxes: a hit counts when either the model's mask or the measured one shows enough
  // octants to judge (a wrong box of a neighbour must not hide a target the detector scored),
  // a miss on a measured object only when both do (nor make a sliver of it a full view).
  SearchObservation JudgedObservation(const ObjectSearchModel& model, const SearchState& rep,
                                      const Measurement& m, const std::vector<int>& assoc,
                                      int first, int last) const;
  ActionChoice Describe(Action a) const;
  // Starts a new quiet streak at this step, or extends the current one (Step, 8.).
  // `probabilities`: TargetProbabilities() after this step's update.
  void TrackQuietSteps(std::vector<double> probabilities, bool scene_changed);
  // Whether `a` moves the robot to a configuration of the quiet streak.
  bool RevisitsQuietView(Action a) const;

  Workspace workspace_;
  SessionOptions options_;
  Rng rng_;
  std::uint64_t planner_seed_;
  std::vector<TrackedObject> objects_;
  std::uint64_t next_object_id_ = 1;
  std::unique_ptr<GridWorld> grid_;
  // The model in use and, while growing, the previous one (the planner points at one of them).
  std::unique_ptr<ObjectSearchModel> model_;
  std::unique_ptr<Planner> planner_;
  // The root belief drawn at a growth step (kept apart from malloc's heaps: it is large).
  world::PageVector<SearchState> particles_;
  SearchState knowledge_;  // what every particle shares: configuration, removals, log-odds
  Configuration config_;
  Action last_action_ = kNoAction;
  int steps_ = 0;
  bool done_ = false;
  bool replays_on_growth_ = false;  // the variant's
  // The steps since the belief last moved: P(target) per object and elsewhere when it did,
  // the configurations the robot viewed from since, and how many steps that is.
  struct QuietStreak {
    std::vector<double> probabilities;
    std::vector<Configuration> visited;
    int steps = 0;
  };
  QuietStreak quiet_;
};

}  // namespace ferret::planner::object_search
