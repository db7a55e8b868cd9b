#include "planner/object_search/object_search_model.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace ferret::planner::object_search {

absl::StatusOr<ObjectSearchModel> ObjectSearchModel::Create(const Workspace& workspace,
                                                            std::vector<KnownObject> objects,
                                                            const ModelOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (absl::Status s = workspace.Validate(); !s.ok()) return s;
  if (objects.size() > static_cast<std::size_t>(kMaxObjects)) {
    return absl::ResourceExhaustedError(fmt::format(
        "{} objects are known, the model holds at most {}", objects.size(), kMaxObjects));
  }
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const KnownObject& o = objects[i];
    if (!o.box.center.allFinite() || !std::isfinite(o.box.yaw) || !o.box.extents.allFinite() ||
        (o.box.extents.array() <= 0.0).any()) {
      return absl::InvalidArgumentError(
          fmt::format("object {}: box must be finite with extents > 0", i));
    }
    if (!(o.moveability >= 0.0 && o.moveability <= 1.0)) {
      return absl::InvalidArgumentError(
          fmt::format("object {}: moveability = {}, must be in [0, 1]", i, o.moveability));
    }
  }
  return ObjectSearchModel(workspace, std::move(objects), options);
}

ObjectSearchModel::ObjectSearchModel(const Workspace& workspace, std::vector<KnownObject> objects,
                                     const ModelOptions& options)
    : workspace_(&workspace),
      objects_(std::move(objects)),
      options_(options),
      bases_(static_cast<int>(workspace.base_poses.size())),
      heads_(static_cast<int>(workspace.head_presets.size())),
      lifts_(static_cast<int>(workspace.lift_levels.size())),
      first_object_action_(bases_ + heads_ + lifts_ + 1) {
  Precompute();
}

bool ObjectSearchModel::FurnitureBlocks(const Eigen::Vector3d& from,
                                        const Eigen::Vector3d& to) const {
  const Eigen::Vector3d d = to - from;
  const double dist = d.norm();
  if (dist < 1e-9) return false;
  const Eigen::Vector3d dir = d / dist;
  for (const PreparedBox& b : furniture_boxes_) {
    if (RayHitsBox(from, dir, dist - 1e-4, b)) return true;
  }
  return false;
}

void ObjectSearchModel::Precompute() {
  const double full_miss = DetectionLogLikelihoodRatio(false, 1.0);
  for (int k = 0; k <= kScaleSteps; ++k) {
    const double f = static_cast<double>(k) / kScaleSteps;
    // A detector that never misses (p_tp = 1) makes a full miss infinitely telling: weigh
    // smaller views linearly there.
    miss_weights_[static_cast<std::size_t>(k)] = static_cast<float>(
        std::isfinite(full_miss) ? DetectionLogLikelihoodRatio(false, f) / full_miss : f);
  }
  for (const Furniture& f : workspace_->furniture) {
    for (const Box& b : f.OccluderBoxes()) furniture_boxes_.emplace_back(b);
  }
  for (const KnownObject& o : objects_) {
    object_boxes_.emplace_back(o.box);
    std::array<Eigen::Vector3d, kOctants>& centers = octant_centers_.emplace_back();
    for (int k = 0; k < kOctants; ++k) {
      centers[static_cast<std::size_t>(k)] = OctantCenter(object_boxes_.back(), k);
    }
  }
  const int n = num_objects();
  cameras_.resize(static_cast<std::size_t>(workspace_->num_configurations()));
  views_.assign(cameras_.size() * static_cast<std::size_t>(n), OctantView{});
  for (int b = 0; b < bases_; ++b) {
    for (int h = 0; h < heads_; ++h) {
      for (int l = 0; l < lifts_; ++l) {
        const Configuration c{b, h, l};
        const int ci = workspace_->ConfigurationIndex(c);
        const Camera camera = workspace_->CameraAt(c);
        cameras_[static_cast<std::size_t>(ci)] = camera;
        const Eigen::Vector3d from = camera.position();
        for (int j = 0; j < n; ++j) {
          OctantView& view = views_[static_cast<std::size_t>(ci * n + j)];
          view.detection_scale = static_cast<float>(
              ScaleOfPixels(camera.ProjectedPixels(objects_[static_cast<std::size_t>(j)].box)));
          for (int o = 0; o < kOctants; ++o) {
            const Eigen::Vector3d& p =
                octant_centers_[static_cast<std::size_t>(j)][static_cast<std::size_t>(o)];
            if (!camera.InFrustum(p) || FurnitureBlocks(from, p)) continue;
            if (options_.self_occlusion &&
                !OctantFaces(object_boxes_[static_cast<std::size_t>(j)], o, from)) {
              continue;
            }
            view.in_view |= static_cast<std::uint8_t>(1u << o);
            const Eigen::Vector3d d = p - from;
            const double dist = d.norm();
            const Eigen::Vector3d dir = d / dist;
            for (int k = 0; k < n; ++k) {
              if (k == j) continue;
              if (RayHitsBox(from, dir, dist - 1e-4, object_boxes_[static_cast<std::size_t>(k)])) {
                view.blockers[static_cast<std::size_t>(o)] |= 1u << k;
              }
            }
          }
        }
      }
    }
  }
}

double ObjectSearchModel::ScaleOfPixels(double pixels) const {
  if (!(options_.detection_full_pixels > 0.0)) return 1.0;
  return std::clamp(pixels / options_.detection_full_pixels, 0.0, 1.0);
}

double ObjectSearchModel::DetectionScale(const State& s, int object) const {
  if (!(options_.detection_full_pixels > 0.0)) return 1.0;
  const int ci = workspace_->ConfigurationIndex(s.config());
  if (object != kGuess) return View(ci, object).detection_scale;
  Box guess;
  guess.center = s.guess();
  guess.extents = options_.target_size;
  return ScaleOfPixels(cameras_[static_cast<std::size_t>(ci)].ProjectedPixels(guess));
}

double ObjectSearchModel::DetectionLogLikelihoodRatio(bool detected, double scale) const {
  const double tp = options_.detection_true_positive, fp = options_.detection_false_positive;
  if (detected) return std::log(tp / fp);
  return std::log((1.0 - scale * tp) / (1.0 - scale * fp));
}

PreparedBox ObjectSearchModel::PreparedGuessBox(const State& s) const {
  PreparedBox b;
  b.center = s.guess();
  b.half = options_.target_size * 0.5;
  return b;  // c = 1, s = 0: exactly cos(0) and sin(0)
}

std::uint32_t ObjectSearchModel::VisibleOctants(const State& s, int object) const {
  const int ci = workspace_->ConfigurationIndex(s.config());
  const Camera& camera = cameras_[static_cast<std::size_t>(ci)];
  const bool guess_present = GuessPresent(s);
  const PreparedBox guess = PreparedGuessBox(s);
  const Eigen::Vector3d from = camera.position();
  std::uint32_t mask = 0;
  if (object == kGuess) {
    if (!guess_present) return 0;
    for (int o = 0; o < kOctants; ++o) {
      const Eigen::Vector3d p = OctantCenter(guess, o);
      if (!camera.InFrustum(p) || FurnitureBlocks(from, p)) continue;
      if (options_.self_occlusion && !OctantFaces(guess, o, from)) continue;
      const Eigen::Vector3d d = p - from;
      const double dist = d.norm();
      const Eigen::Vector3d dir = d / dist;
      bool blocked = false;
      for (int k = 0; k < num_objects() && !blocked; ++k) {
        if ((s.removed >> k) & 1u) continue;
        blocked = RayHitsBox(from, dir, dist - 1e-4, object_boxes_[static_cast<std::size_t>(k)]);
      }
      if (!blocked) mask |= 1u << o;
    }
    return mask;
  }
  if ((s.removed >> object) & 1u) return 0;
  const OctantView& view = View(ci, object);
  for (int o = 0; o < kOctants; ++o) {
    if (!((view.in_view >> o) & 1u)) continue;
    if (view.blockers[static_cast<std::size_t>(o)] & ~s.removed) continue;
    if (guess_present) {
      const Eigen::Vector3d& p =
          octant_centers_[static_cast<std::size_t>(object)][static_cast<std::size_t>(o)];
      const Eigen::Vector3d d = p - from;
      const double dist = d.norm();
      if (RayHitsBox(from, d / dist, dist - 1e-4, guess)) continue;
    }
    mask |= 1u << o;
  }
  return mask;
}

SearchObservation ObjectSearchModel::Observe(State& s, Rng& rng) const {
  Observation obs;
  const auto draw = [&](int object, std::uint32_t mask) {
    if (mask == 0) return;
    const bool is_target = s.target == object;
    if (!DetectorSees(mask)) {
      obs.Set(object, mask, false);
      return;
    }
    const double p =
        is_target ? options_.detection_true_positive : options_.detection_false_positive;
    obs.Set(object, mask, rng.Bernoulli(p * DetectionScale(s, object)));
  };
  for (int j = 0; j < num_objects(); ++j) draw(j, VisibleOctants(s, j));
  draw(kGuess, VisibleOctants(s, kGuess));
  ApplyObservation(s, obs);
  return obs;
}

void ObjectSearchModel::ApplyObservation(State& s, const Observation& o) const {
  const auto apply = [&](int object) {
    const std::uint32_t mask = o.Mask(object);
    if (!DetectorSees(mask)) return;
    auto& lo = s.log_odds[static_cast<std::size_t>(object)];
    float delta = static_cast<float>(options_.log_odds_hit);
    if (!o.Detected(object)) {
      delta = -static_cast<float>(options_.log_odds_miss);
      if (options_.detection_full_pixels > 0.0) delta *= MissWeight(DetectionScale(s, object));
    }
    for (int k = 0; k < kOctants; ++k) {
      if ((mask >> k) & 1u) lo[static_cast<std::size_t>(k)] += delta;
    }
  };
  for (int j = 0; j < num_objects(); ++j) apply(j);
  apply(kGuess);
}

namespace {

// Mean of the `n` smallest (or largest) of eight values.
double MeanOfExtremes(const std::array<float, 8>& v, int n, bool largest) {
  std::array<float, 8> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += sorted[static_cast<std::size_t>(largest ? 7 - i : i)];
  return sum / n;
}

}  // namespace

bool ObjectSearchModel::Declarable(const State& s, int object) const {
  if (object != kGuess && ((s.removed >> object) & 1u)) return false;
  return MeanOfExtremes(s.log_odds[static_cast<std::size_t>(object)], options_.n_odds, false) >=
         options_.declare_threshold;
}

bool ObjectSearchModel::Removable(const State& s, int object) const {
  if ((s.removed >> object) & 1u) return false;
  if (!(objects_[static_cast<std::size_t>(object)].moveability > 0.0)) return false;
  return MeanOfExtremes(s.log_odds[static_cast<std::size_t>(object)], options_.n_odds, true) <=
         options_.remove_threshold;
}

ObjectSearchModel::Kind ObjectSearchModel::Decode(Action a, int* index) const {
  if (a < bases_) {
    *index = a;
    return Kind::kMoveBase;
  }
  if (a < bases_ + heads_) {
    *index = a - bases_;
    return Kind::kMoveHead;
  }
  if (a < bases_ + heads_ + lifts_) {
    *index = a - bases_ - heads_;
    return Kind::kMoveLift;
  }
  if (a == DeclareGuess()) {
    *index = kGuess;
    return Kind::kDeclareGuess;
  }
  const int k = a - first_object_action_;
  *index = k / 2;
  return (k % 2 == 0) ? Kind::kRemove : Kind::kDeclare;
}

double ObjectSearchModel::Transition(State& s, Action a, bool* terminal) const {
  double reward = options_.reward_step;
  *terminal = false;
  int i = 0;
  switch (Decode(a, &i)) {
    case Kind::kMoveBase:
      s.base = static_cast<std::int8_t>(i);
      break;
    case Kind::kMoveHead:
      s.head = static_cast<std::int8_t>(i);
      break;
    case Kind::kMoveLift:
      s.lift = static_cast<std::int8_t>(i);
      break;
    case Kind::kRemove:
      if ((s.movable >> i) & 1u) {
        s.removed |= 1u << i;
      } else {
        reward += options_.reward_failed_remove;
      }
      break;
    case Kind::kDeclare:
    case Kind::kDeclareGuess:
      *terminal = true;
      return s.target == i ? options_.reward_declare : -options_.reward_declare;
  }
  return reward;
}

StepOutcome<SearchObservation> ObjectSearchModel::Step(State& s, Action a, Rng& rng) const {
  StepOutcome<Observation> out;
  out.reward = Transition(s, a, &out.terminal);
  if (!out.terminal) out.observation = Observe(s, rng);
  return out;
}

StepOutcome<SearchObservation> ObjectSearchModel::ReplayStep(State& s, Action a,
                                                             const Observation& o) const {
  StepOutcome<Observation> out;
  out.reward = Transition(s, a, &out.terminal);
  if (!out.terminal) {
    out.observation = o;
    ApplyObservation(s, o);
  }
  return out;
}

void ObjectSearchModel::RootLegalActions(const State& s, ActionList& out) const {
  for (int k = 0; k < bases_; ++k) {
    if (k != s.base) out.push_back(MoveBase(k));
  }
  for (int k = 0; k < heads_; ++k) {
    if (k != s.head) out.push_back(MoveHead(k));
  }
  for (int k = 0; k < lifts_; ++k) {
    if (k != s.lift) out.push_back(MoveLift(k));
  }
  for (int i = 0; i < num_objects(); ++i) {
    if (Removable(s, i)) out.push_back(Remove(i));
    if (Declarable(s, i)) out.push_back(Declare(i));
  }
}

void ObjectSearchModel::LegalActions(const State& s, ActionList& out) const {
  RootLegalActions(s, out);
  if (options_.use_guess && Declarable(s, kGuess)) out.push_back(DeclareGuess());
}

void ObjectSearchModel::PreferredActions(const State& s, ActionList& out) const {
  for (int i = 0; i < num_objects(); ++i) {
    if (Declarable(s, i)) out.push_back(Declare(i));
  }
  if (options_.use_guess && Declarable(s, kGuess)) out.push_back(DeclareGuess());
  if (!out.empty()) return;
  for (int i = 0; i < num_objects(); ++i) {
    if (Removable(s, i)) out.push_back(Remove(i));
  }
}

Action ObjectSearchModel::RolloutAction(const State& s, Rng& rng, bool preferred) const {
  ActionList actions;
  if (preferred) PreferredActions(s, actions);
  if (actions.empty()) LegalActions(s, actions);
  if (actions.empty()) return MoveBase(s.base == 0 && bases_ > 1 ? 1 : 0);
  return actions[static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(actions.size())))];
}

}  // namespace ferret::planner::object_search
