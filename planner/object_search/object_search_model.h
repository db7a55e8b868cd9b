// ObjectSearchModel: the object-search POMDP of GPOMCP.md sections 2-3 as a GenerativeModel.
//
// A model instance is built for one planning step from what is known then: the workspace, the
// detected objects (boxes and move-ability) and the options. What varies per particle is the
// SearchState: the robot configuration, which object is the target (or the guessed object),
// which objects are movable and removed, the octant log-odds, and the guessed object's centre.
// When new objects are detected a new model is built and the states are extended (GPOMCP).
//
// Actions, with ids stable as objects are added:
//   [0, B)             move_base_k      (B stand-off poses)
//   [B, B+H)           move_head_k      (H head presets)
//   [B+H, B+H+L)       move_lift_k      (L lift levels)
//   G = B+H+L          declare_guess    (inside the tree only, never at the root)
//   G + 1 + 2i         remove_i
//   G + 2 + 2i         declare_i
// Moving to the current configuration is not legal. remove_i is legal when object i is not
// removed, r_move > 0 and the mean of its n_odds LARGEST octant log-odds is <= C_d; declare_i
// when the mean of its n_odds SMALLEST is >= C_t (the guess: the same test on its log-odds).
//
// Observation after every non-terminal action: from the new camera, for each non-removed
// object (and the guess when it is the target, i.e. physically there), the mask of octants
// whose centre is in the frustum and whose ray from the camera hits no other non-removed box
// nor furniture (with ModelOptions::self_occlusion, and that show the camera an outer face),
// and, when the mask is not empty, a detection bit drawn with f * p_tp (target) or
// f * p_fp (other), f the view's detection scale (ModelOptions::detection_full_pixels; 1 by
// default). Each visible octant's log-odds moves by +l_hit (detected) or -l_miss times the
// miss's weight at f (1 at f = 1).
//
// Real objects' octant visibility is precomputed per configuration as "blocked by which
// objects, or by furniture", so that any set of removed objects is a mask test; only the
// guessed object, whose centre varies per particle, is ray cast during simulation.
//
// Thread-safety: const after construction; all methods may be called concurrently.
#pragma once

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "absl/hash/hash.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "planner/model.h"
#include "planner/object_search/model_options.h"
#include "planner/object_search/world_types.h"

namespace ferret::planner::object_search {

inline constexpr int kMaxObjects = 24;
inline constexpr int kGuess = kMaxObjects;  // index of the guessed object in per-object arrays

// The limits the workspace accepts fit the state's 8-bit indices and the action list: one move
// per base pose, head preset and lift level, a remove and a declare per object, the guess's.
static_assert(Workspace::kMaxBasePoses <= 127 && Workspace::kMaxHeadPresets <= 127 &&
              Workspace::kMaxLiftLevels <= 127);
static_assert(Workspace::kMaxBasePoses + Workspace::kMaxHeadPresets + Workspace::kMaxLiftLevels +
                  2 * kMaxObjects + 1 <=
              ActionList::kCapacity);

// One detected object as the model sees it for a planning step.
struct KnownObject {
  Box box;
  double moveability = 0.0;  // r_move in [0, 1]
};

struct SearchState {
  std::int8_t base = 0, head = 0, lift = 0;
  std::int8_t target = kGuess;  // index of the target object, or kGuess
  std::uint32_t movable = 0;    // bit i: object i can be picked (hidden)
  std::uint32_t removed = 0;    // bit i: object i was picked away
  // Centre of the guessed object (map frame). Plain floats keep the state trivially copyable
  // (snapshots copy states as bytes).
  std::array<float, 3> guess_center{};

  void set_guess_center(const Eigen::Vector3d& c) {
    guess_center = {static_cast<float>(c.x()), static_cast<float>(c.y()),
                    static_cast<float>(c.z())};
  }
  Eigen::Vector3d guess() const { return {guess_center[0], guess_center[1], guess_center[2]}; }
  // Octant log-odds of being the target, per object and (last) the guess.
  std::array<std::array<float, 8>, kMaxObjects + 1> log_odds{};

  Configuration config() const { return {base, head, lift}; }
};

// Per object 9 bits: the visible-octant mask and the detection bit; the guess last.
struct SearchObservation {
  std::array<std::uint64_t, 4> words{};

  void Set(int object, std::uint32_t mask, bool detected) {
    const int bit = object * 9;
    const std::uint64_t value = (mask & 0xFFu) | (detected ? 0x100u : 0u);
    words[static_cast<std::size_t>(bit / 64)] |= value << (bit % 64);
    if (bit % 64 > 64 - 9)
      words[static_cast<std::size_t>(bit / 64 + 1)] |= value >> (64 - bit % 64);
  }
  void Clear(int object) {
    const int bit = object * 9;
    words[static_cast<std::size_t>(bit / 64)] &= ~(std::uint64_t{0x1FF} << (bit % 64));
    if (bit % 64 > 64 - 9) {
      words[static_cast<std::size_t>(bit / 64 + 1)] &= ~(std::uint64_t{0x1FF} >> (64 - bit % 64));
    }
  }
  std::uint32_t Mask(int object) const { return Field(object) & 0xFFu; }
  bool Detected(int object) const { return (Field(object) & 0x100u) != 0; }
  bool operator==(const SearchObservation&) const = default;
  template <typename H>
  friend H AbslHashValue(H h, const SearchObservation& o) {
    return H::combine(std::move(h), o.words[0], o.words[1], o.words[2], o.words[3]);
  }

 private:
  std::uint32_t Field(int object) const {
    const int bit = object * 9;
    std::uint64_t v = words[static_cast<std::size_t>(bit / 64)] >> (bit % 64);
    if (bit % 64 > 64 - 9) v |= words[static_cast<std::size_t>(bit / 64 + 1)] << (64 - bit % 64);
    return static_cast<std::uint32_t>(v & 0x1FFu);
  }
};

class ObjectSearchModel {
 public:
  using State = SearchState;
  using Observation = SearchObservation;

  // Validates the options, the workspace and the objects (at most kMaxObjects, finite boxes,
  // r_move in [0, 1]); the workspace is borrowed and must outlive the model.
  static absl::StatusOr<ObjectSearchModel> Create(const Workspace& workspace,
                                                  std::vector<KnownObject> objects,
                                                  const ModelOptions& options);

  int num_objects() const { return static_cast<int>(objects_.size()); }
  const std::vector<KnownObject>& objects() const { return objects_; }
  const ModelOptions& options() const { return options_; }
  const Workspace& workspace() const { return *workspace_; }

  // Action ids (see the file comment).
  Action MoveBase(int k) const { return k; }
  Action MoveHead(int k) const { return bases_ + k; }
  Action MoveLift(int k) const { return bases_ + heads_ + k; }
  Action DeclareGuess() const { return first_object_action_ - 1; }
  Action Remove(int i) const { return first_object_action_ + 2 * i; }
  Action Declare(int i) const { return first_object_action_ + 2 * i + 1; }
  enum class Kind { kMoveBase, kMoveHead, kMoveLift, kDeclareGuess, kRemove, kDeclare };
  // The kind of action `a` and its index (k or i).
  Kind Decode(Action a, int* index) const;

  int NumActions() const { return first_object_action_ + 2 * kMaxObjects; }
  double Discount() const { return options_.discount; }
  RewardRange Rewards() const { return {-options_.reward_declare, options_.reward_declare}; }

  StepOutcome<Observation> Step(State& s, Action a, Rng& rng) const;
  // Step with the observation given instead of drawn: the transition, then the log-odds
  // update of `o` (for rebuilding trees from recorded histories).
  StepOutcome<Observation> ReplayStep(State& s, Action a, const Observation& o) const;
  // Whether the guessed object stands in the world of `s` (it is the target, and the model
  // has a guess at all).
  bool GuessPresent(const State& s) const { return options_.use_guess && s.target == kGuess; }
  // The action's effect without the observation; returns the reward and whether it ends.
  double Transition(State& s, Action a, bool* terminal) const;
  // The log-odds update an observation implies: each object's visible octants move by
  // +l_hit when it was detected, -l_miss otherwise, when the detector saw it.
  void ApplyObservation(State& s, const Observation& o) const;
  void LegalActions(const State& s, ActionList& out) const;
  // As LegalActions without declare_guess: the guessed object is not a real object.
  void RootLegalActions(const State& s, ActionList& out) const;
  // Declarations that are legal, else removals that are legal, else nothing.
  void PreferredActions(const State& s, ActionList& out) const;
  Action RolloutAction(const State& s, Rng& rng, bool preferred) const;

  // The observation from the configuration of `s` (visibility, then detection bits drawn with
  // p_tp / p_fp), with the log-odds update it implies applied to `s`. Step calls it after
  // every non-terminal action; exposed for tests and the measurement-level world.
  Observation Observe(State& s, Rng& rng) const;
  // Whether a view showing the octants `mask` of an object tells the detector's verdict on it
  // (ModelOptions::detection_min_octants).
  bool DetectorSees(std::uint32_t mask) const {
    return mask != 0 && std::popcount(mask) >= options_.detection_min_octants;
  }
  // The visible-octant mask of object i (or kGuess) in state `s` from its configuration.
  std::uint32_t VisibleOctants(const State& s, int object) const;
  // The detection scale f in [0, 1] of a view of object i (or kGuess) from the configuration
  // of `s`: min(1, pixels / detection_full_pixels), 1 when that option is 0.
  double DetectionScale(const State& s, int object) const;
  // The log-likelihood ratio, target against not, of a view with detection scale `scale`
  // that detected the object (or did not): log(p_tp / p_fp), or
  // log((1 - f p_tp) / (1 - f p_fp)).
  double DetectionLogLikelihoodRatio(bool detected, double scale) const;

  // The declare/remove tests on one object's (or the guess's) log-odds.
  bool Declarable(const State& s, int object) const;
  bool Removable(const State& s, int object) const;

 private:
  ObjectSearchModel(const Workspace& workspace, std::vector<KnownObject> objects,
                    const ModelOptions& options);
  void Precompute();
  // Octant visibility of real object j from configuration index `ci`, before removals and
  // the guess: bit o of in_view if the octant centre is in the frustum and no furniture blocks
  // it; blockers[o] the objects whose boxes block its ray.
  struct OctantView {
    std::uint8_t in_view = 0;
    float detection_scale = 1.0f;  // DetectionScale from there
    std::array<std::uint32_t, 8> blockers{};
  };
  // f from the pixels a box covers (ModelOptions::detection_full_pixels > 0).
  double ScaleOfPixels(double pixels) const;
  // The weight of a miss at scale f: its log-likelihood ratio over the ratio at f = 1, from a
  // table of kScaleSteps + 1 values (f rounded to the nearest step).
  static constexpr int kScaleSteps = 64;
  float MissWeight(double scale) const {
    return miss_weights_[static_cast<std::size_t>(std::lround(scale * kScaleSteps))];
  }
  const OctantView& View(int config_index, int object) const {
    return views_[static_cast<std::size_t>(config_index * num_objects() + object)];
  }
  // The guess's box, upright and axis-aligned (its yaw is 0), prepared for ray casts.
  PreparedBox PreparedGuessBox(const State& s) const;
  bool FurnitureBlocks(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const;

  const Workspace* workspace_;
  std::vector<KnownObject> objects_;
  ModelOptions options_;
  int bases_, heads_, lifts_;
  int first_object_action_;
  std::vector<Camera> cameras_;                                        // per configuration index
  std::vector<PreparedBox> furniture_boxes_;                           // occluders
  std::vector<PreparedBox> object_boxes_;                              // objects_[i].box, prepared
  std::vector<std::array<Eigen::Vector3d, kOctants>> octant_centers_;  // per object
  std::vector<OctantView> views_;                                      // [config * n + object]
  std::array<float, kScaleSteps + 1> miss_weights_{};                  // MissWeight's table
};

}  // namespace ferret::planner::object_search
