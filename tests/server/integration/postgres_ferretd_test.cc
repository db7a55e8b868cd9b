// ferretd on a PostgreSQL store: a robot's episode survives the server being killed (the new
// process restores the session from the shared store and the episode takes the same actions
// as an uninterrupted one), a second ferretd on the same store is refused, and a robot's
// stream to a replica that lost its session ends so that the robot reconnects.
#include <signal.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "client/sim/remote_episode.h"
#include "tests/server/integration/ferretd_process.h"
#include "tests/server/integration/rpc_helpers.h"
#include "tests/server/store/temp_postgres.h"

namespace ferret::testing {
namespace {

using client::RemoteEpisode;

TEST(PostgresFerretdTest, AKilledServersSessionContinuesFromTheSharedStore) {
  auto pg = TempPostgres::Start();
  ASSERT_TRUE(pg.ok()) << pg.status();
  const sim::Scene scene = LoadScene("table_4");
  std::vector<std::string> expected;
  {
    FerretdProcess uninterrupted;
    ASSERT_TRUE(uninterrupted.Start()) << uninterrupted.log();
    auto stub = uninterrupted.Stub();
    auto e = RemoteEpisode::Start(stub.get(), scene, Deterministic(5));
    ASSERT_TRUE(e.ok()) << e.status();
    ASSERT_TRUE((*e)->Run().ok());
    expected = (*e)->result().actions;
  }
  ASSERT_GE(expected.size(), 3u);

  FerretdProcess server;
  server.set_store((*pg)->url());
  ASSERT_TRUE(server.Start()) << server.log();
  EXPECT_NE(server.log().find("store postgresql://ferret@127.0.0.1:"), std::string::npos)
      << server.log();
  auto stub = server.Stub();
  auto e = RemoteEpisode::Start(stub.get(), scene, Deterministic(5));
  ASSERT_TRUE(e.ok()) << e.status();
  for (int i = 0; i < 2; ++i) ASSERT_TRUE((*e)->Advance().ok());

  // While it runs, a second server on the same store would answer the same sessions.
  FerretdProcess second;
  second.set_store((*pg)->url());
  EXPECT_FALSE(second.Start());
  EXPECT_NE(second.log().find("in use by another ferretd"), std::string::npos) << second.log();

  server.Kill();
  ASSERT_TRUE(server.Start()) << server.log();
  EXPECT_NE(server.log().find("1 sessions restored"), std::string::npos) << server.log();
  auto stub2 = server.Stub();
  ASSERT_TRUE((*e)->Reconnect(stub2.get()).ok());
  ASSERT_TRUE((*e)->Run().ok());
  EXPECT_EQ((*e)->result().actions, expected);
  const v1::Session s = GetSession(*stub2, (*e)->result().session_id);
  EXPECT_EQ(s.steps(), expected.size());
  EXPECT_EQ(s.state(), v1::SESSION_STATE_DONE);
}

// A replica paused past its lease loses its session to another; the robot's stream to it,
// still open, ends UNAVAILABLE at the next step (nothing planned or stored there), and the
// step is answered by the replica that holds the session now.
TEST(PostgresFerretdTest, AStreamToAReplicaThatLostItsSessionEndsAndTheStepIsAnsweredElsewhere) {
  auto pg = TempPostgres::Start();
  ASSERT_TRUE(pg.ok()) << pg.status();
  std::vector<std::unique_ptr<FerretdProcess>> replicas;
  for (const char* id : {"r1", "r2"}) {
    replicas.push_back(std::make_unique<FerretdProcess>(
        std::vector<std::string>{"--replica-id", id, "--lease-seconds", "1"}));
    replicas.back()->set_store((*pg)->url());
    ASSERT_TRUE(replicas.back()->Start()) << replicas.back()->log();
  }
  auto first = replicas[0]->Stub();
  auto second = replicas[1]->Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*first, scene, 7);
  const v1::Observation seen = FirstObservation(scene);

  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto stream = first->Connect(&ctx);
  v1::RobotMessage attach;
  attach.mutable_attach()->set_session_id(s.id());
  v1::ServerMessage in;
  ASSERT_TRUE(stream->Write(attach) && stream->Read(&in));
  ASSERT_TRUE(in.has_attached());
  v1::RobotMessage step;
  step.mutable_observation()->set_sequence(1);
  *step.mutable_observation()->mutable_observation() = seen;
  step.mutable_observation()->mutable_budget()->set_simulations(500);
  ASSERT_TRUE(stream->Write(step) && stream->Read(&in));
  ASSERT_FALSE(in.step().has_error()) << in.step().error().message();

  ASSERT_EQ(kill(replicas[0]->pid(), SIGSTOP), 0);
  bool taken = false;  // the second replica takes the session once the first's lease ends
  for (int i = 0; i < 50 && !taken; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    grpc::ClientContext get;
    v1::GetSessionRequest request;
    request.set_session_id(s.id());
    v1::Session got;
    taken = second->GetSession(&get, request, &got).ok();
  }
  ASSERT_EQ(kill(replicas[0]->pid(), SIGCONT), 0);
  ASSERT_TRUE(taken) << replicas[1]->log();

  step.mutable_observation()->set_sequence(2);
  EXPECT_FALSE(stream->Write(step) && stream->Read(&in));
  const grpc::Status ended = stream->Finish();
  EXPECT_EQ(ended.error_code(), grpc::UNAVAILABLE) << ended.error_message();
  EXPECT_NE(ended.error_message().find("served by another replica"), std::string::npos)
      << ended.error_message();
  v1::StepReply reply;
  v1::PlanningBudget budget;
  budget.set_simulations(500);
  ASSERT_TRUE(Step(*second, s.id(), 2, seen, &reply, budget).ok());
  EXPECT_EQ(reply.sequence(), 2u);
  EXPECT_EQ(GetSession(*second, s.id()).steps(), 2u);
}

}  // namespace
}  // namespace ferret::testing
