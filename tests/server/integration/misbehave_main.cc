// ferret-misbehave: a client that sends ferretd bad input in a loop, for a load benchmark to run
// beside (the server's other sessions must not notice): each pass is the bad-input matrix
// (bad_input_matrix.h) and the inputs that once broke ferretd: 300 base poses, rollouts of 2^30
// steps, a 64-million-cell grid, 20,000 labels, a PNG whose header claims 16384 x 16384 pixels,
// and a 10,000,000-simulation search closed 200 ms into it.
//   ferret-misbehave --server HOST:PORT --scene scenes/table_2.yaml --duration 600
// Prints one line per pass and exits 1 if any answer had a code it must not have.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <grpcpp/create_channel.h>
#include <CLI/CLI.hpp>

#include "client/convert/scene_convert.h"
#include "sim/scene_yaml.h"
#include "tests/server/integration/bad_input_matrix.h"
#include "tests/server/integration/rpc_helpers.h"

namespace ferret::testing {
namespace {

// A PNG signature and an IHDR chunk claiming width x height, and nothing after it.
std::string PngHeader(std::uint32_t width, std::uint32_t height) {
  std::string png("\x89PNG\r\n\x1a\n", 8);
  png += std::string("\0\0\0\x0dIHDR", 8);
  for (const std::uint32_t v : {width, height}) {
    for (int shift = 24; shift >= 0; shift -= 8) png += static_cast<char>((v >> shift) & 0xFF);
  }
  png += std::string("\x08\x02\0\0\0\0\0\0\0", 9);
  return png;
}

// The inputs that broke ferretd once; the failures (codes they must not get).
std::vector<std::string> KnownAttacks(v1::Ferret::Stub& stub, const sim::Scene& scene) {
  std::vector<std::string> failures;
  auto create = [&](const char* what, const std::function<void(v1::SessionConfig&)>& spoil) {
    v1::Session s;
    const grpc::Status st = CreateSpoiled(stub, scene, spoil, &s);
    if (st.error_code() != grpc::INVALID_ARGUMENT && st.error_code() != grpc::RESOURCE_EXHAUSTED) {
      failures.push_back(fmt::format("{}: code {}", what, static_cast<int>(st.error_code())));
    }
    if (st.ok()) (void)CloseSession(stub, s.id());
  };
  create("300 base poses", [](v1::SessionConfig& c) {
    for (int i = 0; i < 300; ++i)
      *c.mutable_workspace()->add_base_poses() = c.workspace().base_poses(0);
  });
  create("rollouts of 2^30 steps", [](v1::SessionConfig& c) {
    c.mutable_planner_options()->set_rollout_max_steps(1u << 30);
  });
  create("a 64-million-cell grid", [](v1::SessionConfig& c) {
    c.mutable_workspace()->mutable_bounds()->mutable_max()->set_x(160.0);
    c.mutable_workspace()->mutable_bounds()->mutable_max()->set_y(160.0);
  });
  create("20,000 labels", [](v1::SessionConfig& c) {
    for (int i = 0; i < 20'000; ++i)
      (*c.mutable_labels())[fmt::format("label{}", i)].assign(8, 'v');
  });
  create("a PNG claiming 16384 x 16384",
         [](v1::SessionConfig& c) { c.mutable_target()->add_images(PngHeader(16384, 16384)); });
  // A search of 10,000,000 simulations without a deadline, closed 200 ms into it.
  const v1::Session s = CreateSession(stub, scene, 1);
  v1::PlanningBudget budget;
  budget.set_simulations(10'000'000);
  auto stepped = std::async(std::launch::async, [&] {
    v1::StepReply reply;
    return Step(stub, s.id(), 1, FirstObservation(scene), &reply, budget).error_code();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  if (CloseSession(stub, s.id()) != grpc::OK) failures.emplace_back("closing a long search");
  if (stepped.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    failures.emplace_back("a closed session's search still ran after 10 s");
  }
  return failures;
}

}  // namespace
}  // namespace ferret::testing

int main(int argc, char** argv) {
  CLI::App app{"ferret-misbehave: bad input in a loop against a ferretd"};
  std::string server = "127.0.0.1:50051";
  std::string scene_path = "scenes/table_2.yaml";
  double duration = 60.0;
  app.add_option("--server", server, "ferretd HOST:PORT");
  app.add_option("--scene", scene_path, "the scene its sessions are made of");
  app.add_option("--duration", duration, "seconds to keep at it");
  CLI11_PARSE(app, argc, argv);
  auto scene = ferret::sim::LoadSceneFile(scene_path);
  if (!scene.ok()) {
    std::fprintf(stderr, "ferret-misbehave: %s\n", std::string(scene.status().message()).c_str());
    return 2;
  }
  auto stub =
      ferret::v1::Ferret::NewStub(grpc::CreateChannel(server, grpc::InsecureChannelCredentials()));
  const auto start = std::chrono::steady_clock::now();
  int passes = 0;
  int rows = 0;
  int failures = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() <
         duration) {
    const ferret::testing::MatrixResult matrix = ferret::testing::RunBadInputMatrix(*stub, *scene);
    const std::vector<std::string> attacks = ferret::testing::KnownAttacks(*stub, *scene);
    ++passes;
    rows += matrix.rows + 6;
    for (const std::string& f : matrix.failures) std::printf("FAILED %s\n", f.c_str());
    for (const std::string& f : attacks) std::printf("FAILED %s\n", f.c_str());
    failures += static_cast<int>(matrix.failures.size() + attacks.size());
    std::printf("ferret-misbehave: pass %d, %d requests so far, %d answered wrongly\n", passes,
                rows, failures);
    std::fflush(stdout);
  }
  return failures == 0 ? 0 : 1;
}
