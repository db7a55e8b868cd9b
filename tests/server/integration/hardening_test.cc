// ferretd against a misbehaving client: every numeric field of CreateSession, Step and
// OverrideNextAction set to NaN, infinities, negative, zero and huge values (a matrix walked by
// reflection, so that a field added to the API is covered without touching this file), the
// limits of input_limits.h, searches that must stop (a closed session, a cancelled committed
// search) and restores that must not loop. A well-behaved session steps beside all of it and
// must never see an error.
#include <sqlite3.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "client/convert/scene_convert.h"
#include "perception/image.h"
#include "tests/server/integration/bad_input_matrix.h"
#include "tests/server/integration/ferretd_process.h"
#include "tests/server/integration/rpc_helpers.h"

namespace ferret::testing {
namespace {

// Steps a session of its own in a loop until stopped, counting errors: the client that must
// not notice the misbehaving one.
class WellBehavedRobot {
 public:
  WellBehavedRobot(v1::Ferret::Stub* stub, const sim::Scene& scene)
      : stub_(stub), scene_(scene), thread_([this] { Loop(); }) {}
  ~WellBehavedRobot() { Stop(); }
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  int steps() const { return steps_; }
  const std::vector<std::string>& errors() const { return errors_; }

 private:
  void Loop() {
    std::uint64_t seed = 1;
    while (!stop_) {
      const v1::Session s = CreateSession(*stub_, scene_, seed++);
      const v1::Observation first = FirstObservation(scene_);
      v1::PlanningBudget budget;
      budget.set_simulations(100);
      v1::StepReply reply;
      grpc::Status st = Step(*stub_, s.id(), 1, first, &reply, budget);
      if (!st.ok()) errors_.push_back(fmt::format("step: {}", st.error_message()));
      ++steps_;
      if (CloseSession(*stub_, s.id()) != grpc::OK) errors_.emplace_back("close");
    }
  }

  v1::Ferret::Stub* stub_;
  const sim::Scene scene_;
  std::atomic<bool> stop_{false};
  std::atomic<int> steps_{0};
  std::vector<std::string> errors_;
  std::thread thread_;
};

// `n` labels k0, k1, ... with values of `value_bytes` bytes.
void AddLabels(v1::SessionConfig& config, int n, std::size_t value_bytes) {
  for (int i = 0; i < n; ++i) {
    (*config.mutable_labels())[fmt::format("k{}", i)].assign(value_bytes, 'v');
  }
}

class HardeningTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(server_.Start()) << server_.log(); }
  FerretdProcess server_;
};

TEST_F(HardeningTest, EveryNumericFieldOfEveryRequestGetsACleanAnswer) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_2");
  const std::int64_t rss_before = server_.ResidentBytes();
  WellBehavedRobot robot(server_.Stub().release(), scene);
  const MatrixResult matrix = RunBadInputMatrix(*stub, scene);
  robot.Stop();
  std::printf(
      "bad-input matrix: %d rows (%zu CreateSession fields, %zu Step fields, %zu "
      "OverrideNextAction fields); the well-behaved robot stepped %d times beside it\n",
      matrix.rows, matrix.create_fields, matrix.step_fields, matrix.override_fields, robot.steps());
  EXPECT_GT(matrix.create_fields, 40u);
  EXPECT_GT(matrix.step_fields, 15u);
  EXPECT_GT(matrix.rows, 300);
  for (const std::string& failure : matrix.failures) ADD_FAILURE() << failure;
  EXPECT_TRUE(robot.errors().empty()) << robot.errors().front();
  EXPECT_GT(robot.steps(), 0);
  // Still serving, and no input made it hoard memory.
  const v1::Session after = CreateSession(*stub, scene, 5);
  v1::StepReply reply;
  EXPECT_TRUE(Step(*stub, after.id(), 1, FirstObservation(scene), &reply).ok());
  const std::int64_t rss_after = server_.ResidentBytes();
  std::printf("ferretd RSS %.0f MB before, %.0f MB after\n", rss_before / 1e6, rss_after / 1e6);
  EXPECT_LT(rss_after, rss_before + (std::int64_t{400} << 20));
}

TEST_F(HardeningTest, EachInputLimitIsRefusedByName) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_2");
  auto create = [&](const std::function<void(v1::SessionConfig&)>& spoil) {
    return CreateSpoiled(*stub, scene, spoil);
  };
  struct Case {
    const char* limit;
    std::function<void(v1::SessionConfig&)> spoil;
  };
  const Case cases[] = {
      {"max_labels", [](auto& c) { AddLabels(c, 65, 1); }},
      {"max_label_bytes", [](auto& c) { AddLabels(c, 20, 1000); }},
      {"max_target_images",
       [](auto& c) {
         for (int i = 0; i < 17; ++i) c.mutable_target()->add_images()->assign(1, 'x');
       }},
      {"max_target_image_bytes",
       [](auto& c) { c.mutable_target()->add_images(std::string((8 << 20) + 1, 'x')); }},
      {"max_tree_depth", [](auto& c) { c.mutable_planner_options()->set_max_depth(1001); }},
      {"max_rollout_steps",
       [](auto& c) { c.mutable_planner_options()->set_rollout_max_steps(1001); }},
      {"max_session_steps", [](auto& c) { c.mutable_planner_options()->set_max_steps(10'001); }},
      {"max_budget_seconds", [](auto& c) { c.mutable_default_budget()->set_seconds(600.5); }},
      {"max_budget_simulations",
       [](auto& c) { c.mutable_default_budget()->set_simulations(10'000'001); }},
  };
  for (const Case& c : cases) {
    const grpc::Status st = create(c.spoil);
    EXPECT_EQ(st.error_code(), grpc::INVALID_ARGUMENT) << c.limit;
    EXPECT_NE(st.error_message().find(fmt::format("limit {}", c.limit)), std::string::npos)
        << c.limit << ": " << st.error_message();
  }
  // At each limit itself: accepted.
  EXPECT_TRUE(create([](auto& c) {
                c.mutable_planner_options()->set_max_depth(1000);
                c.mutable_planner_options()->set_rollout_max_steps(1000);
                AddLabels(c, 64, 1);
              }).ok());

  const v1::Session s = CreateSession(*stub, scene, 3);
  v1::PlanningBudget over;
  over.set_simulations(10'000'001);
  v1::StepReply reply;
  const grpc::Status st = Step(*stub, s.id(), 1, FirstObservation(scene), &reply, over);
  EXPECT_EQ(st.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("limit max_budget_simulations"), std::string::npos)
      << st.error_message();
}

// The limits come from the config file by their names.
TEST(HardeningConfigTest, LimitsAreReadFromTheConfigFile) {
  FerretdProcess probe;
  const std::string config = probe.dir() + "/limits.yaml";
  std::ofstream(config) << "max_labels: 2\nmax_tree_depth: 50\nmax_budget_simulations: 1000\n";
  FerretdProcess server({"--config", config});
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const sim::Scene scene = LoadScene("table_2");
  grpc::ClientContext ctx;
  v1::CreateSessionRequest request;
  *request.mutable_config() = client::SessionConfigFor(scene);
  AddLabels(*request.mutable_config(), 3, 1);
  v1::Session s;
  const grpc::Status st = stub->CreateSession(&ctx, request, &s);
  EXPECT_NE(st.error_message().find("limit max_labels = 2"), std::string::npos)
      << st.error_message();

  std::string out;
  std::ofstream(config) << "max_tree_depth: 0\n";
  EXPECT_EQ(FerretdProcess::RunToExit({"--config", config, "--store", probe.dir() + "/x.db"}, &out),
            2);
  EXPECT_NE(out.find("max_tree_depth"), std::string::npos) << out;
}

// Each WatchSession stream holds a server thread: a principal may hold a few open, the next is
// refused by name, and a stream that ends frees its place.
TEST(HardeningConfigTest, WatchStreamsPerPrincipalAreCapped) {
  FerretdProcess probe;
  const std::string config = probe.dir() + "/watches.yaml";
  std::ofstream(config) << "max_watches_per_principal: 2\n";
  FerretdProcess server({"--config", config});
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const v1::Session s = CreateSession(*stub, LoadScene("table_2"), 1);
  v1::WatchSessionRequest request;
  request.set_session_id(s.id());
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReader<v1::SessionEvent>>> streams;
  auto open = [&] {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    streams.push_back(stub->WatchSession(contexts.back().get(), request));
    v1::SessionEvent first;
    return streams.back()->Read(&first);
  };
  EXPECT_TRUE(open());
  EXPECT_TRUE(open());
  EXPECT_FALSE(open());
  const grpc::Status refused = streams.back()->Finish();
  EXPECT_EQ(refused.error_code(), grpc::RESOURCE_EXHAUSTED);
  EXPECT_NE(refused.error_message().find("limit max_watches_per_principal = 2"), std::string::npos)
      << refused.error_message();
  contexts[0]->TryCancel();
  (void)streams[0]->Finish();
  bool reopened = false;
  for (int i = 0; i < 50 && !reopened; ++i) {  // the server sees the cancel within 200 ms
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    reopened = open();
    if (!reopened) (void)streams.back()->Finish();
  }
  EXPECT_TRUE(reopened);
  for (std::size_t i = 1; i < contexts.size(); ++i) contexts[i]->TryCancel();
}

// Closed sessions leave memory after evict_closed_after_seconds; the store keeps them.
TEST(HardeningConfigTest, ClosedSessionsAreEvictedFromMemory) {
  FerretdProcess probe;
  const std::string config = probe.dir() + "/evict.yaml";
  std::ofstream(config) << "evict_closed_after_seconds: 0\n";
  FerretdProcess server({"--config", config});
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const sim::Scene scene = LoadScene("table_2");
  const v1::Session closed = CreateSession(*stub, scene, 1);
  EXPECT_EQ(CloseSession(*stub, closed.id()), grpc::OK);
  const v1::Session open = CreateSession(*stub, scene, 2);  // the next creation evicts
  grpc::ClientContext ctx;
  v1::GetSessionRequest request;
  request.set_session_id(closed.id());
  v1::Session got;
  const grpc::Status st = stub->GetSession(&ctx, request, &got);
  EXPECT_EQ(st.error_code(), grpc::NOT_FOUND);
  EXPECT_NE(st.error_message().find("no longer in memory"), std::string::npos)
      << st.error_message();
  EXPECT_EQ(GetSession(*stub, open.id()).state(), v1::SESSION_STATE_WAITING);

  // A creation repeated with an evicted session's request id is answered from the store, also
  // after a restart; a listed closed session's is the session itself.
  const auto create = [&](const std::string& request_id, v1::Session* out) {
    grpc::ClientContext c;
    c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    v1::CreateSessionRequest r;
    *r.mutable_config() = client::SessionConfigFor(scene);
    r.mutable_config()->set_seed(5);
    r.set_request_id(request_id);
    return stub->CreateSession(&c, r, out);
  };
  v1::Session first, again;
  ASSERT_TRUE(create("robot-run-1", &first).ok());
  ASSERT_EQ(CloseSession(*stub, first.id()), grpc::OK);
  ASSERT_TRUE(create("robot-run-1", &again).ok());  // still listed
  EXPECT_EQ(again.id(), first.id());
  EXPECT_EQ(again.state(), v1::SESSION_STATE_CLOSED);
  CreateSession(*stub, scene, 3);  // evicts it
  for (int start = 0; start < 2; ++start) {
    const grpc::Status repeated = create("robot-run-1", &again);
    EXPECT_EQ(repeated.error_code(), grpc::FAILED_PRECONDITION) << repeated.error_message();
    EXPECT_NE(repeated.error_message().find("evicted"), std::string::npos)
        << repeated.error_message();
    grpc::ClientContext c;
    request.set_session_id(first.id());
    const grpc::Status gone = stub->GetSession(&c, request, &got);
    EXPECT_EQ(gone.error_code(), grpc::NOT_FOUND);
    EXPECT_NE(gone.error_message().find("no longer in memory"), std::string::npos)
        << gone.error_message();
    server.Kill();
    ASSERT_TRUE(server.Start()) << server.log();
    stub = server.Stub();
  }
}

// A failed authentication is logged with the peer and the reason, never with the token, and
// at most once a second; a token without a principal name stops the server at start.
TEST(HardeningAuthTest, FailedAuthenticationIsLoggedWithoutTheToken) {
  FerretdProcess probe;
  const std::string tokens = probe.dir() + "/tokens";
  std::ofstream(tokens) << "robot robot-1 s3cret-robot-token\n";
  FerretdProcess server({"--token-file", tokens});
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  for (int i = 0; i < 20; ++i) {
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer guessed-token-number-" + std::to_string(i));
    v1::GetSessionRequest request;
    request.set_session_id("s-x");
    v1::Session s;
    EXPECT_EQ(stub->GetSession(&ctx, request, &s).error_code(), grpc::UNAUTHENTICATED);
  }
  const std::string log = server.log();
  EXPECT_NE(log.find("GetSession from ipv4:127.0.0.1"), std::string::npos) << log;
  EXPECT_NE(log.find("authentication failed: unknown token"), std::string::npos) << log;
  EXPECT_EQ(log.find("guessed-token"), std::string::npos) << log;
  std::size_t lines = 0;
  for (std::size_t at = log.find("authentication failed"); at != std::string::npos;
       at = log.find("authentication failed", at + 1)) {
    ++lines;
  }
  EXPECT_LT(lines, 5u);  // 20 failures within well under a few seconds

  const std::string config = probe.dir() + "/nameless.yaml";
  std::ofstream(config) << "tokens:\n  - {token: abcdefgh, name: '', role: robot}\n";
  std::string out;
  EXPECT_EQ(FerretdProcess::RunToExit({"--config", config, "--store", probe.dir() + "/n.db"}, &out),
            2);
  EXPECT_NE(out.find("empty principal name"), std::string::npos) << out;
}

// A search in simulations with no deadline would run for minutes: closing the session ends it
// within a moment, and the step is still answered (with what its search ran).
TEST_F(HardeningTest, ClosingASessionEndsItsLongSearch) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*stub, scene, 7);
  v1::PlanningBudget budget;
  budget.set_simulations(10'000'000);
  auto stepped = std::async(std::launch::async, [&] {
    auto own = server_.Stub();
    v1::StepReply reply;
    const grpc::Status st = Step(*own, s.id(), 1, FirstObservation(scene), &reply, budget);
    return std::make_pair(st, reply);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(CloseSession(*stub, s.id()), grpc::OK);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 5.0);
  ASSERT_EQ(stepped.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  const auto [st, reply] = stepped.get();
  EXPECT_TRUE(st.ok() || st.error_code() == grpc::FAILED_PRECONDITION) << st.error_message();
  if (st.ok()) {
    EXPECT_LT(reply.stats().simulations_fresh(), 10'000'000u);
  }
  EXPECT_EQ(GetSession(*stub, s.id()).state(), v1::SESSION_STATE_CLOSED);
}

// SIGTERM's drain ends within --drain-seconds even while a search without a deadline runs:
// the search is cancelled, and its step committed with what it ran.
TEST(HardeningDrainTest, SigtermEndsALongSearchWithinTheDrain) {
  FerretdProcess server({"--drain-seconds", "1"});
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*stub, scene, 9);
  v1::PlanningBudget budget;
  budget.set_simulations(10'000'000);
  auto stepped = std::async(std::launch::async, [&] {
    auto own = server.Stub();
    v1::StepReply reply;
    return Step(*own, s.id(), 1, FirstObservation(scene), &reply, budget).error_code();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(server.Terminate(), 0);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("SIGTERM to exit with a 10,000,000-simulation search running: %.2f s\n", seconds);
  EXPECT_LT(seconds, 10.0);
  EXPECT_NE(stepped.get(), grpc::OK);  // cut off by the drain
  // The step was committed with what its search ran: the session restores and continues.
  ASSERT_TRUE(server.Start()) << server.log();
  stub = server.Stub();
  EXPECT_EQ(GetSession(*stub, s.id()).state(), v1::SESSION_STATE_WAITING);
}

// Sends step `sequence` of session `id` and cancels the call after `after`, as a robot that
// gives up, or whose connection breaks, leaves a step in flight; the call's status code.
grpc::StatusCode StepCancelledAfter(v1::Ferret::Stub& stub, const std::string& id,
                                    std::uint64_t sequence, const v1::Observation& observation,
                                    const v1::PlanningBudget& budget,
                                    std::chrono::milliseconds after) {
  grpc::ClientContext ctx;
  v1::StepRequest request;
  request.set_session_id(id);
  request.set_sequence(sequence);
  *request.mutable_observation() = observation;
  *request.mutable_budget() = budget;
  v1::StepReply reply;
  auto call =
      std::async(std::launch::async, [&] { return stub.Step(&ctx, request, &reply).error_code(); });
  std::this_thread::sleep_for(after);
  ctx.TryCancel();
  return call.get();
}

// A robot that gave up on a search whose count was committed and resends the step with
// another budget ends that search; the redo record then says what ran, so that a restart
// rebuilds the same session and the resent step gets the answer the search gave.
TEST(HardeningRestoreTest, ASupersededCommittedSearchIsRestoredAsItRan) {
  FerretdProcess server({"--redo-limit-seconds", "300"});
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*stub, scene, 11);
  v1::StepReply first;
  ASSERT_TRUE(Step(*stub, s.id(), 1, FirstObservation(scene), &first).ok());
  // The session's rate is known now: a count without a deadline is committed at once. (The
  // robot stayed where it was: the same view again.)
  const v1::Observation second = FirstObservation(scene);
  v1::PlanningBudget long_search;
  long_search.set_simulations(1'000'000);
  EXPECT_EQ(
      StepCancelledAfter(*stub, s.id(), 2, second, long_search, std::chrono::milliseconds(800)),
      grpc::CANCELLED);
  // Committed, the search runs on after its client left; the quick resend ends it.
  v1::PlanningBudget quick;
  quick.set_simulations(200);
  v1::StepReply answered;
  ASSERT_TRUE(Step(*stub, s.id(), 2, second, &answered, quick).ok());
  EXPECT_TRUE(answered.replayed());
  EXPECT_LT(answered.stats().simulations_fresh(), 1'000'000u);
  EXPECT_NE(server.log().find("cut short at"), std::string::npos) << server.log();

  server.Kill();
  ASSERT_TRUE(server.Start()) << server.log();
  stub = server.Stub();
  v1::StepReply after;
  ASSERT_TRUE(Step(*stub, s.id(), 2, second, &after).ok());
  EXPECT_TRUE(after.replayed());
  EXPECT_EQ(after.action().SerializeAsString(), answered.action().SerializeAsString());
  EXPECT_EQ(after.stats().simulations_fresh(), answered.stats().simulations_fresh());
  EXPECT_EQ(server.log().find("re-executed to"), std::string::npos) << server.log();
}

// A ferretd whose clients' grace (gone_client_grace_seconds) is 0.2 s.
class ShortGraceServer {
 public:
  explicit ShortGraceServer(std::vector<std::string> args) {
    const std::string config = holder_.dir() + "/grace.yaml";
    std::ofstream(config) << "gone_client_grace_seconds: 0.2\n";
    args.insert(args.end(), {"--config", config});
    server_ = std::make_unique<FerretdProcess>(std::move(args));
  }
  FerretdProcess* operator->() { return server_.get(); }

 private:
  FerretdProcess holder_;  // not started: its directory holds the config file
  std::unique_ptr<FerretdProcess> server_;
};

// Polls `done` every 50 ms for up to a minute; whether it came true.
bool Eventually(const std::function<bool()>& done) {
  for (int i = 0; i < 1200; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done();
}

// A step whose client left for longer than the grace, and which nobody resent, is never
// stored with what its search ran by then: the robot's later resend would get that short
// answer, and its episode would differ from one whose connection held. Not committed yet, the
// search ends and the step is not stored (the resend plans it afresh); committed (its record
// stored while it searched), it runs to its count.
TEST(HardeningRestoreTest, AStepItsClientLeftIsNeverStoredCutShort) {
  const sim::Scene scene = LoadScene("table_4");
  const v1::Observation first = FirstObservation(scene);
  v1::PlanningBudget budget;
  budget.set_simulations(400'000);  // about a second of a core: well past the grace
  v1::PlanningBudget short_budget;
  short_budget.set_simulations(2'000);
  {
    // Every step snapshotted after its search: nothing is committed while it runs.
    ShortGraceServer server({"--redo-limit-seconds", "0"});
    ASSERT_TRUE(server->Start()) << server->log();
    auto stub = server->Stub();
    v1::StepReply twin_reply, cut_reply;
    const v1::Session twin = CreateSession(*stub, scene, 14);
    const v1::Session cut = CreateSession(*stub, scene, 14);
    ASSERT_TRUE(Step(*stub, twin.id(), 1, first, &twin_reply, short_budget).ok());
    ASSERT_TRUE(Step(*stub, twin.id(), 2, first, &twin_reply, budget).ok());
    ASSERT_TRUE(Step(*stub, cut.id(), 1, first, &cut_reply, short_budget).ok());
    EXPECT_EQ(StepCancelledAfter(*stub, cut.id(), 2, first, budget, std::chrono::milliseconds(100)),
              grpc::CANCELLED);
    ASSERT_TRUE(Eventually([&] {
      return server->log().find("step 2 search cancelled") != std::string::npos;
    })) << server->log();
    EXPECT_NE(server->log().find("the step is not stored"), std::string::npos) << server->log();
    EXPECT_EQ(GetSession(*stub, cut.id()).next_sequence(), 2u);
    ASSERT_TRUE(Step(*stub, cut.id(), 2, first, &cut_reply, budget).ok());
    EXPECT_FALSE(cut_reply.replayed());
    EXPECT_EQ(cut_reply.stats().simulations_fresh(), twin_reply.stats().simulations_fresh());
    EXPECT_EQ(cut_reply.action().SerializeAsString(), twin_reply.action().SerializeAsString());
  }
  {
    ShortGraceServer server({"--redo-limit-seconds", "300"});
    ASSERT_TRUE(server->Start()) << server->log();
    auto stub = server->Stub();
    v1::StepReply reply;
    const v1::Session s = CreateSession(*stub, scene, 15);
    // The session's rate is known after it: the next count is committed at once.
    ASSERT_TRUE(Step(*stub, s.id(), 1, first, &reply, short_budget).ok());
    EXPECT_EQ(StepCancelledAfter(*stub, s.id(), 2, first, budget, std::chrono::milliseconds(100)),
              grpc::CANCELLED);
    ASSERT_TRUE(Eventually([&] { return GetSession(*stub, s.id()).next_sequence() == 3u; }));
    ASSERT_TRUE(Step(*stub, s.id(), 2, first, &reply, budget).ok());
    EXPECT_TRUE(reply.replayed());
    EXPECT_EQ(reply.stats().simulations_fresh(), 400'000u);
    EXPECT_EQ(server->log().find("search cancelled"), std::string::npos) << server->log();
  }
}

// A robot whose connection broke mid-step reconnects and resends: the search ran on meanwhile
// (gone_client_grace_seconds), so the resend is answered with the search of the whole budget,
// as a twin session that was never cut off answers.
TEST(HardeningRestoreTest, AStepWhoseClientWentAwayIsAnsweredWithItsWholeBudget) {
  FerretdProcess server;
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Observation first = FirstObservation(scene);
  v1::PlanningBudget budget;
  budget.set_simulations(300'000);  // ~0.5 s of a core
  v1::StepReply twin_reply, cut_reply;
  const v1::Session twin = CreateSession(*stub, scene, 12);
  const v1::Session cut = CreateSession(*stub, scene, 12);
  ASSERT_TRUE(Step(*stub, twin.id(), 1, first, &twin_reply, budget).ok());
  ASSERT_TRUE(Step(*stub, twin.id(), 2, first, &twin_reply, budget).ok());
  ASSERT_TRUE(Step(*stub, cut.id(), 1, first, &cut_reply, budget).ok());
  EXPECT_EQ(StepCancelledAfter(*stub, cut.id(), 2, first, budget, std::chrono::milliseconds(100)),
            grpc::CANCELLED);
  ASSERT_TRUE(Step(*stub, cut.id(), 2, first, &cut_reply, budget).ok());
  EXPECT_TRUE(cut_reply.replayed());
  EXPECT_EQ(cut_reply.stats().simulations_fresh(), twin_reply.stats().simulations_fresh());
  EXPECT_EQ(cut_reply.action().SerializeAsString(), twin_reply.action().SerializeAsString());
  EXPECT_EQ(server.log().find("cut short at"), std::string::npos) << server.log();
}

// The resend came while the search still ran, and the search outlasts the grace (a replica
// resumed from a pause is slow to finish it): the resend waits for it and gets its whole
// budget, where a search nobody resent would have been cut at the grace.
TEST(HardeningRestoreTest, AResentStepWaitsForItsSearchBeyondTheGrace) {
  ShortGraceServer server({});
  ASSERT_TRUE(server->Start()) << server->log();
  auto stub = server->Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Observation first = FirstObservation(scene);
  v1::PlanningBudget budget;
  budget.set_simulations(1'000'000);  // ~1.5 s of a core: well past the grace
  v1::StepReply reply;
  const v1::Session s = CreateSession(*stub, scene, 13);
  ASSERT_TRUE(Step(*stub, s.id(), 1, first, &reply, budget).ok());
  EXPECT_EQ(StepCancelledAfter(*stub, s.id(), 2, first, budget, std::chrono::milliseconds(100)),
            grpc::CANCELLED);
  v1::StepReply resent;
  ASSERT_TRUE(Step(*stub, s.id(), 2, first, &resent, budget).ok());
  EXPECT_TRUE(resent.replayed());
  EXPECT_EQ(resent.stats().simulations_fresh(), 1'000'000u);
  EXPECT_EQ(server->log().find("search cancelled"), std::string::npos) << server->log();
}

// Runs `sql` on the store of a stopped server.
void Sql(const std::string& store, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(store.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK)
      << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

// Servers that stopped while restoring a session three times (a crash in re-executing its
// steps) do not try again at the next start: that session is failed, visible as such, and the
// others serve. One restore left unfinished (a replica killed while taking the session over)
// is tried again.
TEST(HardeningRestoreTest, ASessionWhoseRestoreCrashedIsFailedAndTheOthersServe) {
  FerretdProcess server;
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const sim::Scene scene = LoadScene("table_2");
  const v1::Session crashed = CreateSession(*stub, scene, 1);
  const v1::Session damaged = CreateSession(*stub, scene, 2);
  const v1::Session healthy = CreateSession(*stub, scene, 3);
  const v1::Session interrupted = CreateSession(*stub, scene, 4);
  v1::StepReply reply;
  for (const v1::Session* s : {&crashed, &damaged, &healthy, &interrupted}) {
    ASSERT_TRUE(Step(*stub, s->id(), 1, FirstObservation(scene), &reply).ok());
  }
  server.Kill();
  // One as three starts that died inside its restore leave it; one whose redo record is
  // garbage and whose snapshot is gone; one as a single unfinished restore leaves it.
  Sql(server.store(), fmt::format("UPDATE sessions SET restoring = 3 WHERE id = '{}';"
                                  "UPDATE steps SET redo = x'deadbeef' WHERE session_id = '{}';"
                                  "DELETE FROM snapshots WHERE session_id = '{}';"
                                  "UPDATE sessions SET restoring = 1 WHERE id = '{}';",
                                  crashed.id(), damaged.id(), damaged.id(), interrupted.id()));
  ASSERT_TRUE(server.Start()) << server.log();
  stub = server.Stub();
  EXPECT_EQ(GetSession(*stub, interrupted.id()).state(), v1::SESSION_STATE_WAITING);
  EXPECT_TRUE(Step(*stub, interrupted.id(), 2, FirstObservation(scene), &reply).ok());
  server.Kill();
  for (int start = 0; start < 2; ++start) {
    ASSERT_TRUE(server.Start()) << server.log();
    stub = server.Stub();
    for (const v1::Session* s : {&crashed, &damaged}) {
      const v1::Session got = GetSession(*stub, s->id());
      EXPECT_EQ(got.state(), v1::SESSION_STATE_FAILED) << s->id();
      EXPECT_FALSE(got.failure().empty());
      const grpc::Status st = Step(*stub, s->id(), 2, FirstObservation(scene), &reply);
      EXPECT_EQ(st.error_code(), grpc::FAILED_PRECONDITION) << st.error_message();
      EXPECT_NE(st.error_message().find("failed to restore"), std::string::npos);
    }
    EXPECT_NE(GetSession(*stub, crashed.id()).failure().find("stopped while restoring"),
              std::string::npos);
    EXPECT_EQ(GetSession(*stub, healthy.id()).state(), v1::SESSION_STATE_WAITING);
    EXPECT_EQ(GetSession(*stub, interrupted.id()).state(), v1::SESSION_STATE_WAITING);
    server.Kill();  // the second start finds them failed already
  }
  ASSERT_TRUE(server.Start()) << server.log();
  stub = server.Stub();
  EXPECT_EQ(CloseSession(*stub, crashed.id()), grpc::OK);
  EXPECT_EQ(GetSession(*stub, crashed.id()).state(), v1::SESSION_STATE_CLOSED);
}

// Configs carry target images: a page of ListSessions stops before it outgrows a message.
TEST_F(HardeningTest, ListSessionsPagesStayWithinAMessage) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_2");
  // A noise image of 1024 x 1024 pixels: a PNG of about 3 MiB.
  perception::Image noise{1024, 1024, std::vector<std::uint8_t>(std::size_t{1024} * 1024 * 3)};
  std::uint32_t x = 12345;
  for (std::uint8_t& b : noise.bgr) {
    x = x * 1664525u + 1013904223u;
    b = static_cast<std::uint8_t>(x >> 24);
  }
  const std::string png = perception::EncodePng(noise);
  ASSERT_GT(png.size(), std::size_t{3} << 20);
  std::set<std::string> created;
  for (int i = 0; i < 4; ++i) {
    grpc::ClientContext ctx;
    v1::CreateSessionRequest request;
    *request.mutable_config() = client::SessionConfigFor(scene);
    request.mutable_config()->mutable_target()->add_images(png);
    v1::Session s;
    const grpc::Status st = stub->CreateSession(&ctx, request, &s);
    ASSERT_TRUE(st.ok()) << st.error_message();
    created.insert(s.id());
  }
  std::set<std::string> listed;
  std::string token;
  int pages = 0;
  do {
    grpc::ClientContext ctx;
    v1::ListSessionsRequest request;
    request.set_page_size(1000);
    request.set_page_token(token);
    v1::ListSessionsResponse page;
    ASSERT_TRUE(stub->ListSessions(&ctx, request, &page).ok());
    EXPECT_LE(page.ByteSizeLong(), std::size_t{8} << 20);
    for (const v1::Session& s : page.sessions()) listed.insert(s.id());
    token = page.next_page_token();
    ++pages;
  } while (!token.empty() && pages < 10);
  EXPECT_EQ(listed, created);
  EXPECT_GE(pages, 2);
}

}  // namespace
}  // namespace ferret::testing
