// Three ferretd replicas on one PostgreSQL store behind the shipped HAProxy config
// (docker/haproxy.cfg), and ferret-bench through the proxy while one replica is killed
// (SIGKILL) and another is paused past its lease (SIGSTOP, then SIGCONT): every trial
// finishes with the outcome and the actions of an undisturbed run with the same seeds, and each
// session's step log in the store holds exactly the actions its robot was answered (no step
// lost, none answered twice, nothing written by the paused replica after it lost its sessions).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/connection.h"
#include "server/store/postgres_session_store.h"
#include "tests/server/integration/ferretd_process.h"
#include "tests/server/store/temp_postgres.h"

namespace ferret::testing {
namespace {

using Clock = std::chrono::steady_clock;

// `argv` as a child process with `env` added, its output appended to `log`.
pid_t Spawn(const std::vector<std::string>& argv, const std::map<std::string, std::string>& env,
            const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    for (const auto& [k, v] : env) setenv(k.c_str(), v.c_str(), 1);
    std::vector<std::string> copy = argv;
    std::vector<char*> args;
    args.reserve(copy.size() + 1);
    for (std::string& a : copy) args.push_back(a.data());
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
  return pid;
}

// Waits for `pid` at most `seconds`; its exit code, or -1 when it did not end (then killed).
int WaitFor(pid_t pid, double seconds) {
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < until) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -2;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

std::map<std::string, nlohmann::json> Trials(const std::string& jsonl) {
  std::map<std::string, nlohmann::json> out;
  std::ifstream in(jsonl);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line);
    out[j["key"].get<std::string>()] = j;
  }
  return out;
}

// Sessions replica `r` serves now (its own ListSessions, not through the proxy); 0 when it
// does not answer within a second (paused, killed).
int ServedSessions(const FerretdProcess& r) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(1));
  v1::ListSessionsResponse out;
  if (!r.Stub()->ListSessions(&ctx, v1::ListSessionsRequest(), &out).ok()) return 0;
  return out.sessions_size();
}

// Of the replicas not in `skip`, one that serves a session now, waiting up to 10 s for one;
// -1 when none does.
int ReplicaServingASession(const std::vector<std::unique_ptr<FerretdProcess>>& replicas, int skip) {
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < until) {
    for (int i = 0; i < static_cast<int>(replicas.size()); ++i) {
      if (i != skip && ServedSessions(*replicas[static_cast<std::size_t>(i)]) > 0) return i;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return -1;
}

// Steps of 200,000 simulations take ~0.3 s of a core, so that the kill and the pause land
// while episodes run (eight of them, four at once).
std::vector<std::string> BenchArgs(const std::string& server, const std::string& results) {
  const std::string scenes = std::string(FERRET_SOURCE_DIR) + "/scenes/";
  return {FERRET_BENCH_PATH,
          "--servers",
          server,
          "--mode",
          "measurement",
          "--scenes",
          scenes + "table_4.yaml",
          scenes + "hidden_1.yaml",
          "--planners",
          "gpomcp",
          "--budget-sims",
          "200000",
          "--trials",
          "4",
          "--concurrency",
          "4",
          "--seed",
          "21",
          "--results",
          results};
}

TEST(ReplicaFailoverTest, TrialsThroughTheProxyOutliveAKilledAndAPausedReplica) {
  auto pg = TempPostgres::Start();
  ASSERT_TRUE(pg.ok()) << pg.status();
  FerretdProcess alone;
  ASSERT_TRUE(alone.Start()) << alone.log();
  const std::string dir = alone.dir();
  ASSERT_EQ(
      WaitFor(Spawn(BenchArgs(alone.address(), dir + "/alone.jsonl"), {}, dir + "/bench-alone.log"),
              300),
      0)
      << ReadAll(dir + "/bench-alone.log");
  const auto expected = Trials(dir + "/alone.jsonl");
  ASSERT_EQ(expected.size(), 8u);

  std::vector<std::unique_ptr<FerretdProcess>> replicas;
  std::map<std::string, std::string> env;
  for (int i = 1; i <= 3; ++i) {
    replicas.push_back(std::make_unique<FerretdProcess>(
        std::vector<std::string>{"--replica-id", fmt::format("r{}", i), "--lease-seconds", "2"}));
    replicas.back()->set_store((*pg)->url());
    ASSERT_TRUE(replicas.back()->Start()) << replicas.back()->log();
    env[fmt::format("FERRET_REPLICA_{}", i)] = replicas.back()->address();
  }
  const int proxy_port = FreePort();
  env["FERRET_PROXY_LISTEN"] = fmt::format("127.0.0.1:{}", proxy_port);
  const std::string proxy_log = dir + "/haproxy.log";
  const pid_t proxy =
      Spawn({"haproxy", "-db", "-f", std::string(FERRET_SOURCE_DIR) + "/docker/haproxy.cfg"}, env,
            proxy_log);
  const std::string through = fmt::format("127.0.0.1:{}", proxy_port);
  {
    client::ConnectionOptions c;
    c.server = through;
    auto channel = client::MakeChannel(c);
    ASSERT_TRUE(channel.ok());
    ASSERT_TRUE(
        (*channel)->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10)))
        << ReadAll(proxy_log);
  }

  const pid_t bench =
      Spawn(BenchArgs(through, dir + "/replicas.jsonl"), {}, dir + "/bench-replicas.log");
  std::this_thread::sleep_for(std::chrono::seconds(3));
  // A session's id decides its replica, so which replicas serve the four running episodes is
  // chance: the failures go to replicas that serve one.
  const int killed = ReplicaServingASession(replicas, -1);
  ASSERT_GE(killed, 0) << "no replica serves a session 3 s into the run";
  replicas[static_cast<std::size_t>(killed)]->Kill();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const int stopped = ReplicaServingASession(replicas, killed);
  ASSERT_GE(stopped, 0) << "no live replica serves a session after the kill";
  const pid_t paused = replicas[static_cast<std::size_t>(stopped)]->pid();
  ASSERT_EQ(kill(paused, SIGSTOP), 0);
  std::this_thread::sleep_for(std::chrono::seconds(6));  // three leases
  ASSERT_EQ(kill(paused, SIGCONT), 0);
  const int bench_code = WaitFor(bench, 300);
  kill(proxy, SIGTERM);
  WaitFor(proxy, 10);
  ASSERT_EQ(bench_code, 0) << ReadAll(dir + "/bench-replicas.log") << ReadAll(proxy_log);

  std::string logs;  // which replica served, took over and cut what: a failure explains itself
  for (const auto& r : replicas) logs += r->log();
  const auto got = Trials(dir + "/replicas.jsonl");
  ASSERT_EQ(got.size(), expected.size()) << ReadAll(dir + "/bench-replicas.log");
  auto reader = server::PostgresSessionStore::Open((*pg)->url(), 1, {"reader", 5.0});
  ASSERT_TRUE(reader.ok()) << reader.status();
  for (const auto& [key, want] : expected) {
    ASSERT_EQ(got.count(key), 1u) << key;
    const nlohmann::json& trial = got.at(key);
    EXPECT_EQ(trial["outcome"], want["outcome"]) << key;
    EXPECT_EQ(trial["actions"], want["actions"]) << key << "\n" << logs;
    // The store's step log is what the robot was answered, once per step.
    auto steps = (*reader)->LoadStepsAfter(trial["session_id"].get<std::string>(), 0);
    ASSERT_TRUE(steps.ok()) << steps.status();
    std::vector<std::string> logged;
    for (std::size_t i = 0; i < steps->size(); ++i) {
      EXPECT_EQ((*steps)[i].sequence, i + 1) << key;
      logged.push_back((*steps)[i].action);
    }
    EXPECT_EQ(nlohmann::json(logged), trial["actions"]) << key;
  }
  // Both failures hit sessions in flight: the killed replica's were taken over (at once when
  // a robot came back within the lease, else when it ended: the reconnects' timing decides),
  // the paused one's only when its lease ended (what it did after SIGCONT never landed: the
  // step logs above).
  const std::string killed_id = fmt::format("'r{}'", killed + 1);
  const std::string paused_id = fmt::format("'r{}'", stopped + 1);
  EXPECT_NE(logs.find("taken over from replica " + killed_id), std::string::npos) << logs;
  EXPECT_NE(logs.find("taken over from replica " + paused_id + " (lease ended)"), std::string::npos)
      << logs;
  EXPECT_EQ(logs.find("taken over from replica " + paused_id + " (gone)"), std::string::npos)
      << logs;
}

}  // namespace
}  // namespace ferret::testing
