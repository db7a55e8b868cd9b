// The operator CLI as a person uses it: `ferret watch` running in a terminal (tmux) while a
// robot steps the session; the screen must show each step as it arrives, then the end.
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "client/cli/render.h"
#include "client/convert/scene_convert.h"
#include "client/sim/remote_episode.h"
#include "sim/scene_yaml.h"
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

TEST(FerretRenderTest, TableAndHeatMap) {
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

  v1::Belief b;
  b.mutable_grid()->set_rows(2);
  b.mutable_grid()->set_cols(2);
  b.mutable_grid()->set_resolution(0.02);
  const float p[4] = {0.0F, 0.0F, 0.0F, 1.0F};  // all mass in the cell at row 1, col 1
  b.mutable_grid()->set_probabilities(std::string(reinterpret_cast<const char*>(p), sizeof p));
  const std::string map = client::cli::BeliefHeatMap(b, 80, false);
  // Rows 0 and 1 pool into one text row (cells are twice as tall as wide): " @".
  EXPECT_EQ(map.substr(0, 3), " @\n") << map;
  EXPECT_EQ(map.find("support level"), std::string::npos);  // one level: nothing to split
  // On a shelf, the operator sees which board the guess is on.
  const float low[4] = {0.0F, 0.0F, 0.0F, 0.75F}, high[4] = {0.0F, 0.0F, 0.0F, 0.25F};
  for (const auto& [h, v] : {std::pair{0.35, low}, std::pair{0.75, high}}) {
    v1::GridLevel* level = b.mutable_grid()->add_levels();
    level->set_height(h);
    level->set_probabilities(std::string(reinterpret_cast<const char*>(v), sizeof low));
  }
  EXPECT_NE(client::cli::BeliefHeatMap(b, 80, false)
                .find("guess by support level:  0.35 m 75 %  0.75 m 25 %"),
            std::string::npos)
      << client::cli::BeliefHeatMap(b, 80, false);
}

}  // namespace
}  // namespace ferret::testing
