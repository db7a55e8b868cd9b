#include "sim/measurement_world.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include <fmt/format.h>

namespace ferret::sim {

absl::Status WorldOptions::Validate() const {
  const auto prob = [](double p) { return p >= 0.0 && p <= 1.0; };
  if (!prob(miss_probability) || !prob(heavy_failure) || !prob(moveability_movable)) {
    return absl::InvalidArgumentError(
        "WorldOptions: miss_probability, heavy_failure and moveability_movable must be in [0, 1]");
  }
  if (!(target_score_sd >= 0) || !(other_score_sd >= 0) || !(center_noise >= 0) ||
      !(yaw_noise >= 0)) {
    return absl::InvalidArgumentError("WorldOptions: noise levels must be >= 0");
  }
  return absl::OkStatus();
}

std::string_view ToString(EpisodeOutcome o) {
  switch (o) {
    case EpisodeOutcome::kRunning:
      return "running";
    case EpisodeOutcome::kFound:
      return "found";
    case EpisodeOutcome::kWrongDeclaration:
      return "wrong_declaration";
    case EpisodeOutcome::kOutOfSteps:
      return "out_of_steps";
  }
  return "unknown";
}

absl::StatusOr<std::unique_ptr<MeasurementWorld>> MeasurementWorld::Create(
    const Scene& scene, const WorldOptions& options, std::uint64_t seed) {
  if (absl::Status s = scene.Validate(); !s.ok()) return s;
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  std::unique_ptr<MeasurementWorld> w(new MeasurementWorld(scene, options, seed));
  std::vector<planner::object_search::KnownObject> truth;
  for (const SceneObject& o : w->scene_.objects) truth.push_back({o.box, o.movable ? 1.0 : 0.0});
  auto model =
      planner::object_search::ObjectSearchModel::Create(w->scene_.workspace, std::move(truth), {});
  if (!model.ok()) return model.status();
  w->truth_ = std::make_unique<planner::object_search::ObjectSearchModel>(*std::move(model));
  return w;
}

MeasurementWorld::MeasurementWorld(const Scene& scene, const WorldOptions& options,
                                   std::uint64_t seed)
    : scene_(scene), options_(options), rng_(seed) {
  config_ = scene_.workspace.initial;
  state_.target = static_cast<std::int8_t>(scene_.TargetIndex());
  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    if (scene_.objects[i].movable) state_.movable |= 1u << i;
  }
  reported_.resize(scene_.objects.size());
  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    world::Box b = scene_.objects[i].box;
    b.center += Eigen::Vector3d(Normal(), Normal(), 0.0) * options_.center_noise;
    b.yaw += Normal() * options_.yaw_noise;
    reported_[i] = b;
  }
}

double MeasurementWorld::Normal() {
  // Box-Muller from the world's own generator keeps the stream platform-independent.
  const double u1 = std::max(rng_.Uniform01(), 1e-12), u2 = rng_.Uniform01();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
}

world::Measurement MeasurementWorld::Observe() {
  world::Measurement m;
  m.config = config_;
  m.last_action_outcome = last_outcome_;
  state_.base = static_cast<std::int8_t>(config_.base);
  state_.head = static_cast<std::int8_t>(config_.head);
  state_.lift = static_cast<std::int8_t>(config_.lift);
  for (int i = 0; i < static_cast<int>(scene_.objects.size()); ++i) {
    const std::uint32_t mask = truth_->VisibleOctants(state_, i);
    if (std::popcount(mask) < options_.min_visible_octants) continue;
    if (rng_.Bernoulli(options_.miss_probability)) continue;
    world::MeasuredObject o;
    o.track_id = options_.report_track_ids ? static_cast<std::uint64_t>(i) + 1 : 0;
    o.box = reported_[static_cast<std::size_t>(i)];
    o.visible_octants = mask;
    const bool target = i == scene_.TargetIndex();
    o.detection_probability =
        std::clamp(target ? options_.target_score_mean + options_.target_score_sd * Normal()
                          : options_.other_score_mean + options_.other_score_sd * Normal(),
                   0.0, 1.0);
    o.moveability =
        scene_.objects[static_cast<std::size_t>(i)].movable ? options_.moveability_movable : 0.0;
    m.objects.push_back(o);
  }
  return m;
}

std::uint64_t MeasurementWorld::TrackAt(const world::Box& box, double reach) const {
  // The share of the box each object fills, from a 10 x 10 x 10 grid of points in the box.
  constexpr int kGrid = 10;
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(box.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<int> filled(scene_.objects.size(), 0);
  for (int i = 0; i < kGrid; ++i) {
    for (int j = 0; j < kGrid; ++j) {
      for (int k = 0; k < kGrid; ++k) {
        const Eigen::Vector3d unit((i + 0.5) / kGrid - 0.5, (j + 0.5) / kGrid - 0.5,
                                   (k + 0.5) / kGrid - 0.5);
        const Eigen::Vector3d p = box.center + rotation * unit.cwiseProduct(box.extents);
        for (std::size_t o = 0; o < scene_.objects.size(); ++o) {
          if (!removed(static_cast<int>(o)) && scene_.objects[o].box.Contains(p)) ++filled[o];
        }
      }
    }
  }
  std::uint64_t best = 0;
  int most = 0;
  for (std::size_t o = 0; o < filled.size(); ++o) {
    if (filled[o] > most) {
      most = filled[o];
      best = o + 1;
    }
  }
  if (best != 0) return best;
  double nearest = reach;
  for (std::size_t o = 0; o < scene_.objects.size(); ++o) {
    if (removed(static_cast<int>(o))) continue;
    const double d = (scene_.objects[o].box.center - box.center).norm();
    if (d <= nearest) {
      nearest = d;
      best = o + 1;
    }
  }
  return best;
}

void MeasurementWorld::Execute(const planner::object_search::ActionChoice& a,
                               std::uint64_t target_track) {
  last_outcome_ = world::ActionOutcome::kSucceeded;
  const int object = static_cast<int>(target_track) - 1;
  switch (a.kind) {
    case planner::object_search::ObjectSearchModel::Kind::kMoveBase:
    case planner::object_search::ObjectSearchModel::Kind::kMoveHead:
    case planner::object_search::ObjectSearchModel::Kind::kMoveLift:
      config_ = a.After(config_);
      break;
    case planner::object_search::ObjectSearchModel::Kind::kRemove: {
      const bool ok = object >= 0 && object < static_cast<int>(scene_.objects.size()) &&
                      scene_.objects[static_cast<std::size_t>(object)].movable &&
                      !(scene_.objects[static_cast<std::size_t>(object)].heavy &&
                        rng_.Bernoulli(options_.heavy_failure));
      if (ok) {
        state_.removed |= 1u << object;
      } else {
        last_outcome_ = world::ActionOutcome::kFailed;
      }
      break;
    }
    case planner::object_search::ObjectSearchModel::Kind::kDeclare:
    case planner::object_search::ObjectSearchModel::Kind::kDeclareGuess:
      outcome_ = object == scene_.TargetIndex() ? EpisodeOutcome::kFound
                                                : EpisodeOutcome::kWrongDeclaration;
      break;
  }
}

}  // namespace ferret::sim
