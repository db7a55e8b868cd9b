// What CI can check of docker/ without a Docker engine: the image is built with the script CI
// uses, the programs it copies are built, ferretd starts with the image's default arguments,
// its health check passes, and every robot of the compose file runs its episode with the
// arguments the file gives it (the server's address, the scenes' path and the budget mapped
// to this machine).

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "tests/server/integration/ferretd_process.h"

namespace ferret::testing {
namespace {

std::string Quote(const std::string& arg) {
  std::string out(1, '\'');
  for (char c : arg) {
    if (c == '\'') {
      out.append("'\\''");
    } else {
      out.push_back(c);
    }
  }
  out.push_back('\'');
  return out;
}

// `argv` quoted for the shell, after `env` (assignments such as "FERRET_SERVER=...").
std::string CaptureArgv(const std::vector<std::string>& argv, const std::string& env, int* code) {
  std::string command = env;
  for (const std::string& a : argv) {
    command.push_back(' ');
    command.append(Quote(a));
  }
  return Capture(command, code);
}

class DockerFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dockerfile_ = ReadAll(std::string(FERRET_SOURCE_DIR) + "/docker/Dockerfile");
    ASSERT_FALSE(dockerfile_.empty());
    // The programs the runtime image carries: build/release/<dir>/<name> in the copy step.
    const std::regex built(R"(build/release/([A-Za-z0-9_/.-]+))");
    for (auto it = std::sregex_iterator(dockerfile_.begin(), dockerfile_.end(), built);
         it != std::sregex_iterator(); ++it) {
      const std::string relative = (*it)[1];
      programs_[std::filesystem::path(relative).filename().string()] =
          std::string(FERRET_BUILD_DIR) + "/" + relative;
    }
  }

  // The JSON array of the Dockerfile instruction `name` (CMD, HEALTHCHECK's CMD, ENTRYPOINT).
  std::vector<std::string> Instruction(const std::string& name) const {
    std::istringstream lines(dockerfile_);
    std::string line;
    while (std::getline(lines, line)) {
      if (line.rfind(name + " ", 0) != 0) continue;
      const std::size_t open = line.find('[', name.size());
      if (open == std::string::npos) continue;
      return nlohmann::json::parse(line.substr(open)).get<std::vector<std::string>>();
    }
    return {};
  }

  std::string dockerfile_;
  std::map<std::string, std::string> programs_;  // name -> path in this build
};

TEST_F(DockerFilesTest, TheImageIsBuiltAndTestedWithTheScriptsCiRuns) {
  EXPECT_NE(dockerfile_.find("RUN scripts/install-deps.sh"), std::string::npos);
  EXPECT_NE(dockerfile_.find("RUN ./scripts/test.sh"), std::string::npos);
  ASSERT_GE(programs_.size(), 4u);
  for (const auto& [name, path] : programs_) {
    EXPECT_TRUE(std::filesystem::is_regular_file(path)) << name << " is not built at " << path;
  }
  EXPECT_EQ(Instruction("ENTRYPOINT"), std::vector<std::string>{"ferretd"});
}

TEST_F(DockerFilesTest, FerretdStartsWithTheImagesArgumentsAndTheComposeRobotsRun) {
  // The image's default arguments, with this test's address and store.
  std::vector<std::string> args = Instruction("CMD");
  ASSERT_FALSE(args.empty());
  std::vector<std::string> extra;
  const std::string metrics_port_file =
      ::testing::TempDir() + "/docker-metrics-port-" + std::to_string(getpid());
  std::string metrics_listen;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--listen" || args[i] == "--store") {
      ++i;  // FerretdProcess gives its own
      continue;
    }
    if (args[i] == "--metrics-listen" && i + 1 < args.size()) {
      // Any free port here; the image's port is the one Prometheus is told to scrape.
      metrics_listen = args[++i];
      extra.insert(extra.end(),
                   {"--metrics-listen", "127.0.0.1:0", "--metrics-port-file", metrics_port_file});
      continue;
    }
    extra.push_back(args[i]);
  }
  FerretdProcess server(extra);
  ASSERT_TRUE(server.Start()) << server.log();
  ASSERT_FALSE(metrics_listen.empty()) << "the image's ferretd serves no metrics";
  int metrics_port = 0;
  std::ifstream(metrics_port_file) >> metrics_port;
  ASSERT_GT(metrics_port, 0) << server.log();

  // HEALTHCHECK --... CMD ["ferret", "health"]: the compose robots wait for it.
  const std::size_t health = dockerfile_.find("HEALTHCHECK");
  ASSERT_NE(health, std::string::npos);
  const std::size_t open = dockerfile_.find('[', health);
  auto check =
      nlohmann::json::parse(dockerfile_.substr(open, dockerfile_.find(']', open) - open + 1))
          .get<std::vector<std::string>>();
  ASSERT_FALSE(check.empty());
  ASSERT_EQ(programs_.count(check[0]), 1u) << check[0] << " is not in the image";
  check[0] = programs_[check[0]];
  int code = -1;
  std::string out = CaptureArgv(check, "FERRET_SERVER=" + server.address(), &code);
  EXPECT_EQ(code, 0) << out;

  const YAML::Node compose =
      YAML::LoadFile(std::string(FERRET_SOURCE_DIR) + "/docker/compose.yaml");
  ASSERT_TRUE(compose["services"]["ferretd"]) << "compose.yaml has no ferretd service";
  EXPECT_EQ(compose["services"]["ferretd"]["build"]["dockerfile"].as<std::string>(),
            "docker/Dockerfile");
  int robots = 0;
  for (const auto& service : compose["services"]) {
    const YAML::Node s = service.second;
    if (!s["entrypoint"]) continue;
    ++robots;
    auto argv = s["entrypoint"].as<std::vector<std::string>>();
    ASSERT_EQ(programs_.count(argv[0]), 1u) << argv[0] << " is not in the image";
    argv[0] = programs_[argv[0]];
    for (const std::string& a : s["command"].as<std::vector<std::string>>()) argv.push_back(a);
    for (std::size_t i = 1; i + 1 < argv.size(); ++i) {
      if (argv[i] == "--server") argv[i + 1] = server.address();
      if (argv[i] == "--budget-seconds") argv[i + 1] = "0.1";  // the flags are under test
      const std::string image_scenes = "/opt/ferret/scenes/";
      if (argv[i + 1].rfind(image_scenes, 0) == 0) {
        argv[i + 1] =
            std::string(FERRET_SOURCE_DIR) + "/scenes/" + argv[i + 1].substr(image_scenes.size());
      }
    }
    out = CaptureArgv(argv, "", &code);
    EXPECT_EQ(code, 0) << service.first.as<std::string>() << ": " << out;
    EXPECT_NE(out.find("\"outcome\""), std::string::npos) << out;
  }
  EXPECT_GE(robots, 2);

  // Prometheus scrapes the image's metrics port, and its config is valid.
  const std::string prometheus_yml =
      std::string(FERRET_SOURCE_DIR) + "/docker/prometheus/prometheus.yml";
  const YAML::Node prometheus = YAML::LoadFile(prometheus_yml);
  const std::string port = metrics_listen.substr(metrics_listen.rfind(':'));
  bool scraped = false;
  for (const auto& job : prometheus["scrape_configs"]) {
    for (const auto& target : job["static_configs"][0]["targets"]) {
      scraped |= target.as<std::string>() == "ferretd" + port;
    }
  }
  EXPECT_TRUE(scraped) << "prometheus.yml does not scrape ferretd" << port;
  ASSERT_TRUE(compose["services"]["prometheus"]) << "compose.yaml has no prometheus service";
  out = Capture("promtool check config " + prometheus_yml + " 2>&1", &code);
  EXPECT_EQ(code, 0) << out;

  // Every series the Grafana dashboard queries is one the server exposes (after the robots'
  // episodes above, every family has samples).
  const HttpReply scrape = HttpGet(metrics_port, "/metrics");
  ASSERT_EQ(scrape.status, 200);
  const nlohmann::json dashboard = nlohmann::json::parse(
      ReadAll(std::string(FERRET_SOURCE_DIR) + "/docker/grafana-dashboard.json"));
  const std::regex metric(R"(\b((ferret|process)_[a-z_]+))");
  int queried = 0;
  for (const auto& panel : dashboard.at("panels")) {
    for (const auto& target : panel.at("targets")) {
      const std::string expr = target.at("expr").get<std::string>();
      for (auto it = std::sregex_iterator(expr.begin(), expr.end(), metric);
           it != std::sregex_iterator(); ++it) {
        ++queried;
        const std::string name = (*it)[1];
        EXPECT_NE(scrape.body.find("\n" + name), std::string::npos)
            << panel.at("title") << ": " << name << " is not exposed";
      }
    }
  }
  EXPECT_GE(queried, 10);
}

// docker/compose-replicas.yaml: what can be checked without an engine. Each replica runs the
// image with the shared store and an id of its own, ferretd accepts those flags (it refuses a
// replica id without a PostgreSQL store, so the check reaches the store), the proxy is given
// every replica's address and the shipped config, which HAProxy accepts with that environment,
// and the robots talk to the proxy. (The replicas' failover itself is postgres_store_test's.)
TEST_F(DockerFilesTest, TheReplicasComposeFileWiresThreeReplicasBehindTheProxy) {
  const std::string dir = std::string(FERRET_SOURCE_DIR) + "/docker/";
  const YAML::Node compose = YAML::LoadFile(dir + "compose-replicas.yaml");
  ASSERT_TRUE(compose["services"]["postgres"]);
  ASSERT_TRUE(compose["services"]["proxy"]);
  std::set<std::string> ids;
  std::set<std::string> addresses;
  for (const auto& service : compose["services"]) {
    const std::string name = service.first.as<std::string>();
    if (name.rfind("ferretd-", 0) != 0) continue;
    const auto args = service.second["command"].as<std::vector<std::string>>();
    std::map<std::string, std::string> flags;
    for (std::size_t i = 0; i + 1 < args.size(); ++i) {
      if (args[i].rfind("--", 0) == 0) flags[args[i]] = args[i + 1];
    }
    EXPECT_EQ(flags["--replica-id"], name);
    ids.insert(flags["--replica-id"]);
    EXPECT_EQ(flags["--store"].rfind("postgresql://", 0), 0u) << name;
    EXPECT_NE(flags["--store"].find("@postgres:5432/"), std::string::npos) << name;
    addresses.insert(name + flags["--listen"].substr(flags["--listen"].rfind(':')));
    // The shared part comes by a YAML merge key (<<: *ferretd), which yaml-cpp keeps as a key.
    const YAML::Node image =
        service.second["image"] ? service.second["image"] : service.second["<<"]["image"];
    ASSERT_TRUE(image) << name;
    EXPECT_EQ(image.as<std::string>(), "ferret:latest") << name;
  }
  EXPECT_EQ(ids.size(), 3u);
  // The replica flags as this build's ferretd reads them: refused with a SQLite store (so the
  // flags parsed), the message naming the rule.
  std::string out;
  const int code = FerretdProcess::RunToExit(
      {"--listen", "127.0.0.1:0", "--store", ::testing::TempDir() + "/replica.db", "--replica-id",
       "ferretd-1", "--lease-seconds", "5"},
      &out);
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find("needs a shared store"), std::string::npos) << out;

  const YAML::Node proxy = compose["services"]["proxy"];
  std::set<std::string> routed;
  std::string env = "FERRET_PROXY_LISTEN=127.0.0.1:1";
  for (const auto& kv : proxy["environment"]) {
    const std::string key = kv.first.as<std::string>();
    if (key.rfind("FERRET_REPLICA_", 0) == 0) {
      routed.insert(kv.second.as<std::string>());
      env += " " + key + "=127.0.0.1:" + std::to_string(1 + static_cast<int>(routed.size()));
    }
  }
  EXPECT_EQ(routed, addresses);
  EXPECT_EQ(proxy["volumes"][0].as<std::string>(), "./haproxy.cfg:/etc/haproxy/haproxy.cfg:ro");
  int check = -1;
  out = Capture(env + " haproxy -c -f " + dir + "haproxy.cfg", &check);
  EXPECT_EQ(check, 0) << out;
  int robots = 0;
  for (const auto& service : compose["services"]) {
    if (!service.second["entrypoint"]) continue;
    ++robots;
    const auto args = service.second["command"].as<std::vector<std::string>>();
    EXPECT_EQ(args.at(1), "proxy:50051") << service.first.as<std::string>();
  }
  EXPECT_GE(robots, 1);
}

}  // namespace
}  // namespace ferret::testing
