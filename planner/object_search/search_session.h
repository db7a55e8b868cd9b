// SearchSession: the real-world loop of the GPOMCP appendix (Algorithm 1) for one search, with
// no transport: a measurement in, the next action out.
//
// Each Step(measurement):
//  1. checks the measurement (INVALID_ARGUMENT, nothing changed, when it is malformed);
//  2. associates the measured objects with the known ones (the robot's track id when given,
//     else the nearest known centre within `association_distance`); the others are new and
//     get the next object ids; a known object keeps its first box, so that the model's
//     geometry (and with it the tree's observations) stays fixed;
//  3. updates the grid world of the guessed target from the view;
//  4. updates the particles with the executed action and the observation of the known
//     objects: the transition (a removal must agree with the reported outcome), the log-odds
//     of what was seen, and a weight from the detector model, then resamples. The observation
//     used is the model's predicted octant masks for the real configuration (the measured
//     masks only decide whether an object was seen), so that it is one the tree can contain;
//  5. moves the tree to the child of (action, observation);
//  6. when new objects were detected, grows the state: each particle gets the new objects
//     (move-ability drawn from r_move, the target moving to a new object with the posterior
//     of the detection given the grid world's mass under it); then, by planner:
//       gpomcp, gpomcp_ucb1: the recorded histories through the new root are extended with the
//         new objects (old objects occlude the new ones, not the reverse; steps whose old
//         observations the new objects would have changed are marked approximate) and the
//         tree is rebuilt from them (Algorithms 2, 3, 5);
//       pomcp_f, pomcp: the tree restarts from scratch;
//  7. draws each particle's guessed object from the grid world (log-odds reset), plans within
//     the stop condition, and returns the action with statistics.
// The first Step has no executed action: it only sets up the belief from what is seen.
//
// Thread-safety: none (one Step at a time); Step itself uses PomcpOptions::threads threads.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "planner/object_search/grid_world.h"
#include "planner/object_search/object_search_model.h"
#include "planner/object_search/workspace.h"
#include "planner/pomcp.h"

namespace ferret::planner::object_search {

enum class PlannerKind { kGpomcp, kGpomcpUcb1, kPomcpF, kPomcp };
std::string_view ToString(PlannerKind k);
// "gpomcp", "gpomcp_ucb1", "pomcp_f" or "pomcp".
bool ParsePlannerKind(std::string_view text, PlannerKind* out);

enum class ActionOutcome { kUnspecified, kSucceeded, kFailed, kNotExecuted };

struct MeasuredObject {
  std::uint64_t track_id = 0;  // the robot's id, 0 when it does not track
  Box box;
  std::uint32_t visible_octants = 0;
  double detection_probability = 0.0;  // the detector's score that this is the target
  double moveability = 0.0;            // r_move
};

struct Measurement {
  Configuration config;  // the configuration the robot is in now
  ActionOutcome last_action_outcome = ActionOutcome::kUnspecified;
  std::vector<MeasuredObject> objects;
};

struct TrackedObject {
  std::uint64_t id = 0;  // session object id, from 1, never reused
  std::uint64_t track_id = 0;
  Box box;
  double moveability = 0.0;
  int times_seen = 0;
  bool removed = false;
};

struct SessionOptions {
  PlannerKind planner = PlannerKind::kGpomcp;
  PomcpOptions pomcp = DefaultPomcpOptions();
  ModelOptions model;
  GridWorldOptions grid;
  double association_distance = 0.06;  // metres between box centres
  int max_steps = 50;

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
};

struct SessionStep {
  ActionChoice action;
  PlanStats plan;
  int new_objects = 0;
  int particles = 0;
  double effective_particles = 0.0;  // of the weights before resampling
  bool depleted = false;             // no particle explained the observation: reinitialised
  std::uint64_t inherited_visits = 0;
  std::uint64_t replayed = 0;          // histories replayed into the tree (GPOMCP)
  std::uint64_t replayed_approximate = 0;
  double replay_seconds = 0.0;
  double update_seconds = 0.0;  // association, grid, particles, growth (without replay)
};

class SearchSession {
 public:
  // The workspace is copied. INVALID_ARGUMENT for invalid options or workspace.
  static absl::StatusOr<std::unique_ptr<SearchSession>> Create(const Workspace& workspace,
                                                               const SessionOptions& options,
                                                               std::uint64_t seed);

  // See the file comment. FAILED_PRECONDITION once the session is done.
  absl::StatusOr<SessionStep> Step(const Measurement& measurement, const StopCondition& stop);

  const Workspace& workspace() const { return workspace_; }
  const SessionOptions& options() const { return options_; }
  const std::vector<TrackedObject>& objects() const { return objects_; }
  const GridWorld& grid() const { return *grid_; }
  // Share of particles in which each known object is the target (same order as objects()).
  std::vector<double> TargetProbabilities() const;
  int steps() const { return steps_; }
  bool done() const { return done_; }

 private:
  SearchSession(const Workspace& workspace, const SessionOptions& options, std::uint64_t seed);
  using Planner = Pomcp<ObjectSearchModel>;

  absl::Status CheckMeasurement(const Measurement& m) const;
  // Indices into objects_ per measured object (new objects appended).
  std::vector<int> Associate(const Measurement& m, int* new_count);
  absl::Status RebuildModel();
  void UpdateParticles(const SearchObservation& o, ActionOutcome outcome, SessionStep* st);
  void GrowParticles(std::vector<SearchState>& states, int first_new, const Measurement& m,
                     const std::vector<int>& assoc, const std::vector<double>& target_prior,
                     Rng& rng) const;
  std::vector<std::vector<Planner::Replay>> ExtendHistories(int first_new, const Measurement& m,
                                                            const std::vector<int>& assoc,
                                                            const std::vector<double>& prior);
  SearchState Representative() const;
  SearchObservation RealObservation(const ObjectSearchModel& model, const SearchState& rep,
                                    const Measurement& m, const std::vector<int>& assoc,
                                    int first, int last) const;
  std::vector<SearchState> FreshParticles(Rng& rng) const;
  void DrawGuesses(std::vector<SearchState>& states, Rng& rng) const;
  ActionChoice Describe(Action a) const;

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
  std::vector<SearchState> particles_;
  Configuration config_;
  Action last_action_ = kNoAction;
  int steps_ = 0;
  bool done_ = false;
};

}  // namespace ferret::planner::object_search
