#include "tests/server/integration/rpc_helpers.h"

#include <chrono>

#include <gtest/gtest.h>

#include "client/convert/scene_convert.h"
#include "sim/measurement_world.h"
#include "sim/scene_yaml.h"

namespace ferret::testing {

sim::Scene LoadScene(const std::string& name) {
  auto scene = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/" + name + ".yaml");
  EXPECT_TRUE(scene.ok()) << scene.status();
  return *scene;
}

v1::Session GetSession(v1::Ferret::Stub& stub, const std::string& id) {
  grpc::ClientContext ctx;
  v1::GetSessionRequest request;
  request.set_session_id(id);
  v1::Session s;
  EXPECT_TRUE(stub.GetSession(&ctx, request, &s).ok());
  return s;
}

v1::Observation FirstObservation(const sim::Scene& scene, std::uint64_t seed) {
  auto world = sim::MeasurementWorld::Create(scene, {}, seed);
  return client::ToObservation((*world)->Observe(), scene.workspace, 0);
}

v1::Session CreateSession(v1::Ferret::Stub& stub, const sim::Scene& scene, std::uint64_t seed,
                          const std::string& token) {
  grpc::ClientContext ctx;
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  v1::CreateSessionRequest request;
  *request.mutable_config() = client::SessionConfigFor(scene);
  request.mutable_config()->set_seed(seed);
  request.mutable_config()->mutable_default_budget()->set_simulations(300);
  v1::Session s;
  const grpc::Status st = stub.CreateSession(&ctx, request, &s);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return s;
}

grpc::Status CreateSpoiled(v1::Ferret::Stub& stub, const sim::Scene& scene,
                           const std::function<void(v1::SessionConfig&)>& spoil,
                           v1::Session* created) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  v1::CreateSessionRequest request;
  *request.mutable_config() = client::SessionConfigFor(scene);
  spoil(*request.mutable_config());
  v1::Session s;
  return stub.CreateSession(&ctx, request, created != nullptr ? created : &s);
}

grpc::Status Step(v1::Ferret::Stub& stub, const std::string& id, std::uint64_t sequence,
                  const v1::Observation& observation, v1::StepReply* reply,
                  const v1::PlanningBudget& budget) {
  grpc::ClientContext ctx;
  v1::StepRequest request;
  request.set_session_id(id);
  request.set_sequence(sequence);
  *request.mutable_observation() = observation;
  *request.mutable_budget() = budget;
  return stub.Step(&ctx, request, reply);
}

client::RemoteEpisodeOptions Deterministic(std::uint64_t seed, std::uint64_t sims) {
  client::RemoteEpisodeOptions o;
  o.budget.set_simulations(sims);
  o.session_seed = seed;
  o.world_seed = seed;
  return o;
}

}  // namespace ferret::testing
