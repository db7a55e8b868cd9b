// The operator CLI as a person uses it: `ferret watch` running in a terminal (tmux) while a
// robot steps the session; the screen must show each step as it arrives, then the end.
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/cli/belief_map.h"
#include "client/cli/render.h"
#include "client/convert/scene_convert.h"
#include "client/sim/remote_episode.h"
#include "sim/scene_yaml.h"
#include "tests/perception/test_data.h"
#include "tests/server/integration/ferretd_process.h"

namespace ferret::testing {
namespace {

std::string Shell(const std::string& command) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) return out;
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), p)) > 0) out.append(buffer.data(), n);
  pclose(p);
  return out;
}

// Polls the pane until it contains `text` (or 10 s pass); returns the last capture.
std::string WaitForScreen(const std::string& pane, const std::string& text) {
  std::string screen;
  for (int i = 0; i < 200; ++i) {
    screen = Shell("tmux capture-pane -p -t " + pane);
    if (screen.find(text) != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return screen;
}

TEST(FerretWatchTest, ScreenFollowsTheSessionLive) {
  if (Shell("command -v tmux").empty()) GTEST_SKIP() << "tmux is not installed";
  FerretdProcess server;
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  auto scene = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/table_4.yaml");
  ASSERT_TRUE(scene.ok());
  client::RemoteEpisodeOptions o;
  o.budget.set_simulations(300);
  o.session_seed = 9;
  auto episode = client::RemoteEpisode::Start(stub.get(), *scene, o);
  ASSERT_TRUE(episode.ok());
  const std::string id = (*episode)->result().session_id;

  const std::string pane = "ferret-watch-" + std::to_string(getpid());
  Shell("tmux kill-session -t " + pane + " 2>/dev/null");
  Shell("tmux new-session -d -s " + pane + " -x 160 -y 45 'FERRET_SERVER=" + server.address() +
        " " + FERRET_CLI_PATH + " watch " + id + "; sleep 30'");
  std::string screen = WaitForScreen(pane, "ferret watch " + id);
  EXPECT_NE(screen.find("waiting"), std::string::npos) << screen;

  ASSERT_TRUE((*episode)->Advance().ok());
  const std::string first = client::cli::DescribeAction((*episode)->last_reply().action());
  screen = WaitForScreen(pane, first);
  EXPECT_NE(screen.find(first), std::string::npos) << screen;
  EXPECT_NE(screen.find("step 1"), std::string::npos) << screen;

  ASSERT_TRUE((*episode)->Run().ok());
  screen = WaitForScreen(pane, "session done.");
  EXPECT_NE(screen.find("session done."), std::string::npos) << screen;
  const std::string last = client::cli::DescribeAction((*episode)->last_reply().action());
  EXPECT_NE(screen.find(last), std::string::npos) << screen;
  Shell("tmux kill-session -t " + pane);
}

TEST(FerretCliTest, ExitCodesSayWhatWentWrong) {
  FerretdProcess server;
  ASSERT_TRUE(server.Start()) << server.log();
  const std::string cli = std::string(FERRET_CLI_PATH) + " --server " + server.address();
  auto code = [](const std::string& command) {
    const int status = std::system((command + " >/dev/null 2>&1").c_str());
    return WEXITSTATUS(status);
  };
  EXPECT_EQ(code(cli + " sessions"), 0);
  EXPECT_EQ(code(cli + " health"), 0);
  EXPECT_EQ(code(cli + " show s-nope"), 4);
  EXPECT_EQ(code(cli + " frobnicate"), 2);
  EXPECT_EQ(code(std::string(FERRET_CLI_PATH) + " --server 127.0.0.1:1 --timeout 2 sessions"), 3);
  EXPECT_EQ(code(std::string(FERRET_CLI_PATH) + " --server 127.0.0.1:1 --timeout 2 health"), 2);
  const std::string out = Shell(cli + " show s-nope 2>&1");
  EXPECT_NE(out.find("no session 's-nope'"), std::string::npos) << out;
}

TEST(FerretRenderTest, SessionTable) {
  v1::Session s;
  s.set_id("s-abc");
  s.set_state(v1::SESSION_STATE_PAUSED);
  s.set_steps(3);
  s.set_created_at(1000.0);
  s.mutable_config()->set_planner(v1::PLANNER_KIND_POMCP_F);
  s.mutable_last_action()->mutable_remove_object()->set_object_id(4);
  const std::string table = client::cli::SessionTable({s}, false, 1030.0);
  EXPECT_NE(table.find("s-abc"), std::string::npos);
  EXPECT_NE(table.find("paused"), std::string::npos);
  EXPECT_NE(table.find("pomcp_f"), std::string::npos);
  EXPECT_NE(table.find("remove object 4"), std::string::npos);
  EXPECT_NE(table.find("30s"), std::string::npos);
}

// Row and column of `ch` in the map part of `text` (before the legend); {-1, -1} if absent.
std::pair<int, int> Find(const std::string& text, char ch) {
  int row = 0;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    const std::string line = text.substr(start, end - start);
    if (line.rfind("x ", 0) == 0) break;  // the legend
    if (const std::size_t c = line.find(ch); c != std::string::npos) {
      return {row, static_cast<int>(c)};
    }
    ++row;
    start = end + 1;
  }
  return {-1, -1};
}

TEST(FerretRenderTest, TheBeliefMapPutsObjectsPosesAndFurnitureWhereTheyAre) {
  // A 1.0 x 0.5 m table at x in [0.5, 1.5]; the grid covers it in 5 cm cells.
  v1::Workspace ws;
  v1::Furniture* table = ws.add_furniture();
  table->mutable_box()->mutable_center()->set_x(1.0);
  table->mutable_box()->mutable_extents()->set_x(1.0);
  table->mutable_box()->mutable_extents()->set_y(0.5);
  for (double y : {0.0, 0.5}) ws.add_base_poses()->mutable_pose()->set_y(y);
  v1::Belief b;
  v1::GridWorld* g = b.mutable_grid();
  g->set_rows(10);
  g->set_cols(20);
  g->set_resolution(0.05);
  g->mutable_origin()->set_x(0.5);
  g->mutable_origin()->set_y(-0.25);
  std::vector<float> p(200, 0.0F);
  p[8 * 20 + 3] = 1.0F;  // the guess at (0.675, 0.175)
  g->set_probabilities(std::string(reinterpret_cast<const char*>(p.data()), p.size() * 4));
  for (const auto& [x, y, prob] : {std::tuple{0.8, -0.15, 0.2}, std::tuple{1.3, 0.15, 0.7}}) {
    v1::ObjectBelief* o = b.add_objects();
    o->set_object_id(static_cast<std::uint64_t>(b.objects_size()) + 2);
    o->mutable_box()->mutable_center()->set_x(x);
    o->mutable_box()->mutable_center()->set_y(y);
    o->set_target_probability(prob);
  }
  b.set_base_pose_index(1);
  v1::Action declare;
  declare.mutable_declare_target()->set_object_id(4);
  const std::string map = client::cli::BeliefMap(b, ws, declare, {.max_cols = 60});
  const auto a = Find(map, 'a'), second = Find(map, 'b'), robot = Find(map, '@');
  const auto other = Find(map, '0'), guess = Find(map, '%');
  ASSERT_GE(a.first, 0) << map;
  ASSERT_GE(second.first, 0) << map;
  ASSERT_GE(robot.first, 0) << map;
  ASSERT_GE(other.first, 0) << map;
  ASSERT_GE(guess.first, 0) << map;
  EXPECT_LT(second.first, a.first) << "b has the larger y: higher up\n" << map;
  EXPECT_GT(second.second, a.second) << "and the larger x: further right\n" << map;
  EXPECT_LT(robot.first, other.first) << "the robot stands at pose 1, y = 0.5\n" << map;
  EXPECT_LT(robot.second, a.second) << map;
  EXPECT_LT(guess.second, a.second) << map;
  EXPECT_NE(map.find('#'), std::string::npos) << map;
  EXPECT_NE(map.find("most likely  DECLARED"), std::string::npos) << map;
  EXPECT_EQ(map.find("support level"), std::string::npos);  // one level: nothing to split
  // On a shelf, the operator sees which board the guess is on.
  for (const auto& [h, share] : {std::pair{0.35, 0.75F}, std::pair{0.75, 0.25F}}) {
    v1::GridLevel* level = g->add_levels();
    level->set_height(h);
    std::vector<float> lp(200, 0.0F);
    lp[8 * 20 + 3] = share;
    level->set_probabilities(std::string(reinterpret_cast<const char*>(lp.data()), 800));
  }
  const std::string shelf = client::cli::BeliefMap(b, ws, {}, {.max_cols = 60});
  EXPECT_NE(shelf.find("guess by support level:  0.35 m 75 %  0.75 m 25 %"), std::string::npos)
      << shelf;
  EXPECT_EQ(shelf.find("DECLARED"), std::string::npos);
}

// `ferret-sim --trace` records what the operator's picture shows over an episode, and
// scripts/plot-trace.py draws it.
TEST(FerretSimTraceTest, EachStepsObjectsAndTheirProbabilitiesAreRecordedAndPlotted) {
  FerretdProcess server;
  ASSERT_TRUE(server.Start()) << server.log();
  const std::string dir = server.dir();
  int code = -1;
  const std::string out =
      Capture(std::string(FERRET_BUILD_DIR) + "/client/ferret-sim --server " + server.address() +
                  " --scene " + FERRET_SOURCE_DIR + "/scenes/hidden_2.yaml --mode measurement " +
                  "--budget-sims 1500 --seed 3 --quiet --json --trace " + dir + "/trace.json 2>&1",
              &code);
  ASSERT_EQ(code, 0) << out;
  const nlohmann::json result = nlohmann::json::parse(out.substr(out.rfind("{\"")));
  const nlohmann::json trace = nlohmann::json::parse(ReadAll(dir + "/trace.json"));
  ASSERT_EQ(trace["steps"].size(), result["steps"].get<std::size_t>());
  EXPECT_EQ(trace["outcome"], result["outcome"]);
  std::size_t seen = 0;
  for (std::size_t i = 0; i < trace["steps"].size(); ++i) {
    const nlohmann::json& step = trace["steps"][i];
    EXPECT_EQ(step["action"], result["actions"][i]);
    // Objects are only ever added, and each step's probabilities sum to at most 1.
    EXPECT_GE(step["objects"].size(), seen);
    seen = step["objects"].size();
    double total = 0.0;
    for (const auto& o : step["objects"]) total += o["p"].get<double>();
    EXPECT_LE(total, 1.0 + 1e-6);
  }
  // The declared object is the most likely one of the last step.
  const std::string last = trace["steps"].back()["action"];
  ASSERT_EQ(last.rfind("declare object ", 0), 0u) << last;
  const std::uint64_t declared = std::stoull(last.substr(15));
  std::uint64_t best = 0;
  double best_p = -1.0;
  for (const auto& o : trace["steps"].back()["objects"]) {
    if (o["p"].get<double>() > best_p) best_p = o["p"], best = o["id"];
  }
  EXPECT_EQ(best, declared);

  const std::string plot = Capture(std::string(FERRET_SOURCE_DIR) + "/scripts/plot-trace.py " +
                                       dir + "/trace.json -o " + dir + "/trace.png 2>&1",
                                   &code);
  EXPECT_EQ(code, 0) << plot;
  EXPECT_EQ(ReadAll(dir + "/trace.png").substr(0, 4), "\x89PNG");
}

// `ferret-sim --record` writes the frames a sensor-level run sent; `--replay` streams them
// through a new session and, with the same planner, seed and budget, the planner answers every
// frame as it did in the recording run.
TEST(FerretSimRecordingTest, AReplayOfARecordedRunAnswersEveryFrameAsTheRunDid) {
  FerretdProcess server;
  ASSERT_TRUE(server.Start()) << server.log();
  const std::string dir = server.dir() + "/recording";
  const std::string sim = std::string(FERRET_BUILD_DIR) + "/client/ferret-sim --server " +
                          server.address() + " --budget-sims 1500 --seed 1 --quiet --json ";
  int code = -1;
  const std::string run =
      Capture(sim + "--scene " + FERRET_SOURCE_DIR +
                  "/scenes/hidden_1.yaml --mode sensor --record " + dir + " 2>&1",
              &code);
  ASSERT_EQ(code, 0) << run;
  const nlohmann::json result = nlohmann::json::parse(run.substr(run.rfind("{\"")));
  const nlohmann::json index = nlohmann::json::parse(ReadAll(dir + "/recording.json"));
  ASSERT_EQ(index["frames"].size(), result["steps"].get<std::size_t>());
  EXPECT_EQ(index["format"], "ferret-recording-1");
  EXPECT_FALSE(index["target_images"].empty());
  EXPECT_FALSE(ReadAll(dir + "/" + index["frames"][0]["cloud"].get<std::string>()).empty());

  const std::string replay = Capture(sim + "--replay " + dir + " 2>&1", &code);
  ASSERT_EQ(code, 0) << replay;
  // The last line is the JSON object.
  const std::string last_line = replay.substr(replay.rfind('\n', replay.size() - 2) + 1);
  const nlohmann::json replayed = nlohmann::json::parse(last_line);
  ASSERT_EQ(replayed["frames"].size(), index["frames"].size()) << replay;
  for (std::size_t k = 0; k < index["frames"].size(); ++k) {
    v1::Action answered;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(index["frames"][k]["answered"].dump(),
                                                            &answered)
                    .ok());
    EXPECT_EQ(replayed["frames"][k]["action"], client::cli::DescribeAction(answered))
        << "frame " << k + 1 << "\n"
        << replay;
    EXPECT_GT(replayed["frames"][k]["perception_seconds"].get<double>(), 0.0);
  }
  // Not a recording: a clear error, exit 2.
  const std::string missing = Capture(sim + "--replay " + server.dir() + " 2>&1", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(missing.find("no recording.json"), std::string::npos) << missing;
}

// The real tabletop clouds Debian ships (python3-pcl's examples), each wrapped as a one-frame
// recording by ferret-wrap-pcd, go through ferretd's perception on replay: the stereo mug scene
// gives the mug, the Kinect milk scene (its file in an OpenGL-style camera frame) the carton,
// the detergent and the bleach bottle, 20 to 30 cm tall on the floor.
TEST(FerretSimRecordingTest, RealTabletopCloudsReplayThroughPerception) {
  using perception::testing::RequireTestData;
  const std::string mug = RequireTestData("table_scene_mug_stereo_textured.pcd");
  const std::string milk_scene = RequireTestData("milk_cartoon_all_small_clorox.pcd");
  const std::string milk = RequireTestData("correspondence_grouping/milk.pcd");
  ASSERT_FALSE(mug.empty() || milk_scene.empty() || milk.empty());
  FerretdProcess server;
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  auto replay = [&](const std::string& pcd, const std::string& extra) {
    const std::string dir = server.dir() + "/" + std::filesystem::path(pcd).stem().string();
    int code = -1;
    const std::string wrapped = Capture(std::string(FERRET_BUILD_DIR) + "/client/ferret-wrap-pcd " +
                                            pcd + " --out " + dir + " " + extra + " 2>&1",
                                        &code);
    EXPECT_EQ(code, 0) << wrapped;
    const std::string out = Capture(
        std::string(FERRET_BUILD_DIR) + "/client/ferret-sim --quiet --json --budget-sims 500 " +
            "--server " + server.address() + " --replay " + dir + " 2>&1",
        &code);
    EXPECT_EQ(code, 0) << out;
    const nlohmann::json j = nlohmann::json::parse(out.substr(out.rfind('\n', out.size() - 2) + 1));
    grpc::ClientContext ctx;
    v1::GetBeliefRequest request;
    request.set_session_id(j["session_id"].get<std::string>());
    v1::Belief belief;
    EXPECT_TRUE(stub->GetBelief(&ctx, request, &belief).ok());
    return belief;
  };
  auto tall = [](const v1::Belief& b, double lo, double hi) {
    int n = 0;
    for (const auto& o : b.objects()) n += o.box().extents().z() > lo && o.box().extents().z() < hi;
    return n;
  };

  const v1::Belief cup = replay(mug, "");
  // The mug, 11 cm tall, and the most likely target (its own crop is the reference image).
  ASSERT_GE(cup.objects_size(), 1);
  EXPECT_EQ(tall(cup, 0.07, 0.15), 1) << cup.DebugString();
  double best = 0;
  for (const auto& o : cup.objects()) best = std::max(best, o.target_probability());
  EXPECT_GT(best, 0.1);

  const v1::Belief floor = replay(milk_scene, "--target-model " + milk);
  EXPECT_GE(tall(floor, 0.18, 0.32), 3) << floor.DebugString();
}

}  // namespace
}  // namespace ferret::testing
