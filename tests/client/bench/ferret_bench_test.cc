// ferret-bench against a real ferretd: the report's table, and an interrupted run that
// resumes from its results file instead of starting over.

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/server/integration/ferretd_process.h"

namespace ferret::testing {
namespace {

TEST(FerretBenchTest, ReportsAndResumes) {
  FerretdProcess server;
  ASSERT_TRUE(server.Start()) << server.log();
  const std::string dir = server.dir();
  const std::string results = dir + "/results.jsonl";
  const std::string scenes = std::string(FERRET_SOURCE_DIR) + "/scenes/";
  const std::string base = std::string(FERRET_BENCH_PATH) + " --servers " + server.address() +
                           " --scenes " + scenes + "table_2.yaml " + scenes +
                           "hidden_1.yaml --planners gpomcp,pomcp_f --budget-sims 300 "
                           "--concurrency 2 --results " +
                           results;
  int code = 0;
  // A first run of 1 trial per cell stands for an interrupted run of 2.
  std::string out = Capture(base + " --trials 1", &code);
  ASSERT_EQ(code, 0) << out;
  out = Capture(base + " --trials 2 --json " + dir + "/report.json", &code);
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("4 of 8 trials already in"), std::string::npos) << out;
  EXPECT_NE(out.find("| hidden_1 | 4 | pomcp_f |"), std::string::npos) << out;

  std::ifstream in(results);
  int lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  EXPECT_EQ(lines, 8);  // every trial once
  nlohmann::json report = nlohmann::json::parse(std::ifstream(dir + "/report.json"));
  ASSERT_EQ(report.size(), 4u);
  for (const auto& cell : report) {
    EXPECT_EQ(cell["trials"], 2);
    for (const char* key :
         {"scene", "planner", "success_rate", "mean_discounted_reward", "ci95_discounted_reward",
          "mean_steps", "ci95_steps", "mean_planning_seconds", "replayed_simulation_share"}) {
      EXPECT_TRUE(cell.contains(key)) << key;
    }
    // gpomcp compared with pomcp_f trial by trial, over both trials (resumed ones included).
    if (cell["planner"] == "gpomcp") {
      ASSERT_TRUE(cell.contains("paired")) << cell.dump();
      EXPECT_EQ(cell["paired"]["baseline"], "pomcp_f");
      EXPECT_EQ(cell["paired"]["trials"], 2);
      EXPECT_LE(
          cell["paired"]["trials_higher"].get<int>() + cell["paired"]["trials_lower"].get<int>(),
          2);
    } else {
      EXPECT_FALSE(cell.contains("paired")) << cell.dump();
    }
  }
  EXPECT_NE(out.find("paired with pomcp_f"), std::string::npos) << out;
  EXPECT_NE(out.find("| table_2 | gpomcp | "), std::string::npos) << out;
}

TEST(FerretBenchTest, RefusesABaselineThatDoesNotRun) {
  int code = 0;
  const std::string scenes = std::string(FERRET_SOURCE_DIR) + "/scenes/";
  const std::string out =
      Capture(std::string(FERRET_BENCH_PATH) + " --servers 127.0.0.1:1 --scenes " + scenes +
                  "table_2.yaml --planners gpomcp --baseline pomcp_f --trials 1",
              &code);
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find("--baseline 'pomcp_f' is not one of --planners"), std::string::npos) << out;
}

}  // namespace
}  // namespace ferret::testing
