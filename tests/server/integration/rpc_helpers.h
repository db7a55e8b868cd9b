// Small helpers the ferretd integration tests share: a scene of the suite, one unary call each
// for CreateSession, GetSession and Step, the first observation a robot would send.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include <grpcpp/grpcpp.h>

#include "client/sim/remote_episode.h"
#include "ferret/v1/service.grpc.pb.h"
#include "sim/scene.h"

namespace ferret::testing {

// scenes/<name>.yaml of the source tree.
sim::Scene LoadScene(const std::string& name);

// The session, which must exist.
v1::Session GetSession(v1::Ferret::Stub& stub, const std::string& id);

// The first observation a robot in `scene` would send.
v1::Observation FirstObservation(const sim::Scene& scene, std::uint64_t seed = 1);

// A session of `scene` with seed `seed` and a default budget of 300 simulations; it must be
// created. `token`: sent as the bearer token when not empty.
v1::Session CreateSession(v1::Ferret::Stub& stub, const sim::Scene& scene, std::uint64_t seed,
                          const std::string& token = "");

// CreateSession with `scene`'s config after `spoil` changed it (20 s deadline).
grpc::Status CreateSpoiled(v1::Ferret::Stub& stub, const sim::Scene& scene,
                           const std::function<void(v1::SessionConfig&)>& spoil,
                           v1::Session* created = nullptr);

// Deterministic episodes: simulations, not seconds, and fixed seeds.
client::RemoteEpisodeOptions Deterministic(std::uint64_t seed, std::uint64_t sims = 400);

grpc::Status Step(v1::Ferret::Stub& stub, const std::string& id, std::uint64_t sequence,
                  const v1::Observation& observation, v1::StepReply* reply,
                  const v1::PlanningBudget& budget = {});

}  // namespace ferret::testing
