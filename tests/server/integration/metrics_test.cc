// ferretd's Prometheus endpoint (--metrics-listen) on a real ferretd: what a scrape shows after
// sessions stepped and failed calls, that promtool accepts it, and who may scrape it.
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <grpcpp/client_context.h>
#include <gtest/gtest.h>

#include "absl/strings/escaping.h"
#include "tests/server/integration/ferretd_process.h"
#include "tests/server/integration/rpc_helpers.h"

namespace ferret::testing {
namespace {

std::string BasicAuth(const std::string& user, const std::string& password) {
  return "Basic " + absl::Base64Escape(user + ":" + password);
}

// A ferretd with metrics on a free port; the port is read from its --metrics-port-file.
class MetricsServer {
 public:
  explicit MetricsServer(std::vector<std::string> extra = {}) {
    static std::atomic<int> serial{0};
    port_file_ = fmt::format("{}/ferretd-metrics-{}-{}", ::testing::TempDir(), getpid(), ++serial);
    extra.insert(extra.end(),
                 {"--metrics-listen", "127.0.0.1:0", "--metrics-port-file", port_file_});
    server_ = std::make_unique<FerretdProcess>(extra);
  }
  bool Start() {
    if (!server_->Start()) return false;
    std::ifstream(port_file_) >> port_;
    return port_ > 0;
  }
  FerretdProcess& process() { return *server_; }
  int port() const { return port_; }

 private:
  std::string port_file_;
  std::unique_ptr<FerretdProcess> server_;
  int port_ = 0;
};

// The value of the sample whose line starts with `series` (name and labels as exposed), -1
// when there is none.
double Sample(const std::string& text, const std::string& series) {
  const std::string key = series + " ";
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
    if (at == 0 || text[at - 1] == '\n') return std::stod(text.substr(at + key.size()));
  }
  return -1.0;
}

TEST(FerretdMetricsTest, AScrapeShowsCallsStepsSessionsAndPhasesAndPassesPromtool) {
  MetricsServer server;
  ASSERT_TRUE(server.Start()) << server.process().log();
  // Before anything happened every family is there, at zero.
  const HttpReply empty = HttpGet(server.port(), "/metrics");
  ASSERT_EQ(empty.status, 200);
  EXPECT_EQ(Sample(empty.body, "ferret_steps_total"), 0.0);
  EXPECT_EQ(Sample(empty.body, "ferret_planning_seconds_count"), 0.0);
  EXPECT_EQ(Sample(empty.body, R"(ferret_sessions{planner="gpomcp",state="waiting"})"), 0.0);

  auto stub = server.process().Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*stub, scene, 7);
  const v1::Observation o = FirstObservation(scene);
  v1::StepReply reply;
  ASSERT_TRUE(Step(*stub, s.id(), 1, o, &reply).ok());
  ASSERT_TRUE(Step(*stub, s.id(), 1, o, &reply).ok());  // a resend: answered again, not planned
  EXPECT_TRUE(reply.replayed());
  const std::uint64_t simulations = reply.stats().simulations_fresh();
  grpc::ClientContext ctx;
  v1::GetSessionRequest unknown;
  unknown.set_session_id("no-such-session");
  v1::Session ignored;
  ASSERT_EQ(stub->GetSession(&ctx, unknown, &ignored).error_code(), grpc::NOT_FOUND);

  const HttpReply scrape = HttpGet(server.port(), "/metrics");
  ASSERT_EQ(scrape.status, 200);
  const std::string& m = scrape.body;
  EXPECT_EQ(Sample(m, R"(ferret_rpc_requests_total{code="OK",method="CreateSession"})"), 1.0);
  EXPECT_EQ(Sample(m, R"(ferret_rpc_requests_total{code="OK",method="Step"})"), 2.0);
  EXPECT_EQ(Sample(m, R"(ferret_rpc_requests_total{code="NOT_FOUND",method="GetSession"})"), 1.0);
  EXPECT_EQ(Sample(m, R"(ferret_rpc_duration_seconds_count{method="Step"})"), 2.0);
  EXPECT_EQ(Sample(m, R"(ferret_rpc_duration_seconds_bucket{method="Step",le="+Inf"})"), 2.0);
  EXPECT_EQ(Sample(m, "ferret_steps_total"), 1.0);
  EXPECT_EQ(Sample(m, "ferret_steps_resent_total"), 1.0);
  EXPECT_EQ(Sample(m, R"(ferret_simulations_total{kind="fresh"})"),
            static_cast<double>(simulations));
  EXPECT_GT(simulations, 0u);
  EXPECT_EQ(Sample(m, "ferret_planning_seconds_count"), 1.0);
  EXPECT_GT(Sample(m, "ferret_planning_seconds_sum"), 0.0);
  EXPECT_EQ(Sample(m, "ferret_store_commit_seconds_count"), 1.0);
  EXPECT_EQ(Sample(m, R"(ferret_sessions{planner="gpomcp",state="waiting"})"), 1.0);
  EXPECT_EQ(Sample(m, "ferret_planning_workers"), 2.0);
  EXPECT_GT(Sample(m, "ferret_store_size_bytes"), 0.0);
  EXPECT_GT(Sample(m, "process_resident_memory_bytes"), 1e6);

  const std::string file = server.process().dir() + "/scrape.txt";
  std::ofstream(file) << m;
  int code = -1;
  const std::string lint = Capture("promtool check metrics < " + file, &code);
  EXPECT_EQ(code, 0) << lint;
  EXPECT_EQ(lint, "") << "promtool: " << lint;
  EXPECT_EQ(HttpGet(server.port(), "/elsewhere").status, 404);
}

TEST(FerretdMetricsTest, WithTokensOnlyAnOperatorMayScrape) {
  const std::string tokens = ::testing::TempDir() + "/ferret-metrics-tokens.txt";
  std::ofstream(tokens) << "robot robot-a tok-a\noperator alice tok-op\n";
  MetricsServer server({"--token-file", tokens});
  ASSERT_TRUE(server.Start()) << server.process().log();
  EXPECT_EQ(HttpGet(server.port(), "/metrics").status, 401);
  EXPECT_EQ(HttpGet(server.port(), "/metrics", BasicAuth("alice", "nope")).status, 401);
  EXPECT_EQ(HttpGet(server.port(), "/metrics", BasicAuth("robot-a", "tok-a")).status, 401);
  EXPECT_EQ(HttpGet(server.port(), "/metrics", BasicAuth("bob", "tok-op")).status, 401);
  const HttpReply ok = HttpGet(server.port(), "/metrics", BasicAuth("alice", "tok-op"));
  EXPECT_EQ(ok.status, 200);
  EXPECT_EQ(Sample(ok.body, "ferret_steps_total"), 0.0);
}

TEST(FerretdMetricsTest, AnAddressThatCannotWorkIsRefusedAtStart) {
  std::string out;
  EXPECT_EQ(FerretdProcess::RunToExit({"--listen", "127.0.0.1:0", "--store", "/tmp/x.db",
                                       "--metrics-listen", "0.0.0.0:0"},
                                      &out),
            2);
  EXPECT_NE(out.find("metrics_listen = '0.0.0.0:0' is not loopback"), std::string::npos) << out;
  EXPECT_EQ(
      FerretdProcess::RunToExit(
          {"--listen", "127.0.0.1:0", "--store", "/tmp/x.db", "--metrics-listen", "9464"}, &out),
      2);
  EXPECT_NE(out.find("must be HOST:PORT"), std::string::npos) << out;
  // A port another process holds: the server does not start half-monitored.
  MetricsServer first;
  ASSERT_TRUE(first.Start()) << first.process().log();
  const std::string dir = first.process().dir();
  EXPECT_EQ(
      FerretdProcess::RunToExit({"--listen", "127.0.0.1:0", "--store", dir + "/other.db",
                                 "--metrics-listen", fmt::format("127.0.0.1:{}", first.port())},
                                &out),
      1);
  EXPECT_NE(out.find("cannot serve metrics on"), std::string::npos) << out;
}

}  // namespace
}  // namespace ferret::testing
