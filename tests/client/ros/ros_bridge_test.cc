// The ROS bridge end to end, every part a real process: a ROS master, ferretd on loopback with
// its SQLite store, the simulated robot node (ferret_sim_robot: rendered frames on topics, tf,
// joint states, the executive), ferret_ros_bridge and ferret_find_object sending the goal. A
// search through ROS must reach what the direct client reaches on the same scene with the same
// seeds, action for action; the episode it recorded as a bag, played back with `rosbag play`
// to a fresh bridge and server, must reach it again.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/sim/remote_episode.h"
#include "sim/scene_yaml.h"
#include "tests/server/integration/ferretd_process.h"
#include "tests/server/integration/rpc_helpers.h"

namespace ferret::testing {
namespace {

namespace fs = std::filesystem;

constexpr std::uint64_t kSeed = 1;
constexpr std::uint64_t kSimulations = 400;

// A child process in its own process group (rosbag's wrapper starts its player as a child),
// its output in `log`; killed with the group when it goes out of scope.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::vector<std::string>& env,
        const std::string& log) {
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      dup2(fd, 1);
      dup2(fd, 2);
      for (const std::string& e : env) putenv(strdup(e.c_str()));
      std::vector<char*> args;
      args.reserve(argv.size() + 1);
      for (const std::string& a : argv) args.push_back(strdup(a.c_str()));
      args.push_back(nullptr);
      execvp(args[0], args.data());
      _exit(127);
    }
  }
  ~Child() { Stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  // Waits up to `seconds` for the exit; its code, or -1 when it still runs.
  int Wait(double seconds) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (pid_ > 0) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (std::chrono::steady_clock::now() > deadline) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  void Stop() {
    if (pid_ <= 0) return;
    kill(-pid_, SIGINT);
    if (Wait(5) == -1) {
      kill(-pid_, SIGKILL);
      Wait(5);
    }
  }

 private:
  pid_t pid_ = -1;
};

int FreePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  const bool ok = bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
                  getsockname(s, reinterpret_cast<sockaddr*>(&a), &n) == 0;
  close(s);
  return ok ? ntohs(a.sin_port) : 0;
}

bool Listening(int port, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    const int s = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const bool ok = connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    close(s);
    if (ok) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

nlohmann::json ReadJson(const std::string& path) {
  const std::string text = ReadAll(path);
  return nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
}

std::string Node(const char* name) { return std::string(FERRET_ROS_BIN) + "/" + name; }

// A node's command line under a name of its own: private parameters stay on the master after
// a node exits, and the next node of the same name would read them (ROS 1 does that).
std::vector<std::string> Named(std::vector<std::string> args) {
  static int count = 0;
  args.push_back("__name:=" + fs::path(args[0]).filename().string() + "_" +
                 std::to_string(++count));
  return args;
}

class RosBridgeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(fs::temp_directory_path() / ("ferret-ros-" + std::to_string(getpid())));
    fs::create_directories(*dir_);
    const int port = FreePort();
    env_ = new std::vector<std::string>{"ROS_MASTER_URI=http://127.0.0.1:" + std::to_string(port),
                                        "ROS_HOSTNAME=127.0.0.1", "ROS_HOME=" + *dir_ + "/ros",
                                        "ROS_LOG_DIR=" + *dir_ + "/ros/log",
                                        // the nodes' logs as they go, to read while they run
                                        "ROSCONSOLE_STDOUT_LINE_BUFFERED=1"};
    master_ = new Child({"rosmaster", "--core", "-p", std::to_string(port)}, *env_,
                        *dir_ + "/master.log");
    master_up_ = Listening(port, 20);
  }
  static void TearDownTestSuite() {
    delete master_;
    master_ = nullptr;
    std::error_code ignored;
    fs::remove_all(*dir_, ignored);
    delete dir_;
    delete env_;
  }

  void SetUp() override {
    ASSERT_TRUE(master_up_) << ReadAll(*dir_ + "/master.log");
    ASSERT_TRUE(server_.Start()) << server_.log();
  }

  static std::string Scene(const std::string& name) {
    return std::string(FERRET_SOURCE_DIR) + "/scenes/" + name + ".yaml";
  }

  // The direct client's episode: ferret-sim's sensor mode without localization noise.
  client::RemoteEpisodeResult Direct(
      const std::string& scene, client::FrameGeometry geometry = client::FrameGeometry::kCloud) {
    auto loaded = sim::LoadSceneFile(Scene(scene));
    EXPECT_TRUE(loaded.ok()) << loaded.status();
    client::RemoteEpisodeOptions o = Deterministic(kSeed, kSimulations);
    o.sensor_frames = true;
    o.frame_geometry = geometry;
    auto stub = server_.Stub();
    auto episode = client::RemoteEpisode::Start(stub.get(), *loaded, o);
    EXPECT_TRUE(episode.ok()) << episode.status();
    const absl::Status run = (*episode)->Run();
    EXPECT_TRUE(run.ok()) << run;
    return (*episode)->result();
  }

  std::vector<std::string> BridgeArgs(const std::string& scene,
                                      std::vector<std::string> extra = {}) {
    std::vector<std::string> a = {
        Node("ferret_ros_bridge"), "_server:=" + server_.address(), "_scene:=" + Scene(scene),
        "_budget_simulations:=" + std::to_string(kSimulations), "_seed:=" + std::to_string(kSeed)};
    a.insert(a.end(), extra.begin(), extra.end());
    return Named(a);
  }

  // ferret_find_object with the target images in `images`; its JSON result.
  nlohmann::json FindObject(const std::string& images, const std::string& out, int* code,
                            const std::string& timeout = "120") {
    std::vector<std::string> a = {Node("ferret_find_object"), "--json", "--timeout", timeout};
    for (const auto& e : fs::directory_iterator(images)) a.push_back(e.path().string());
    Child client({"sh", "-c", ShellJoin(a) + " > " + out + ".json 2> " + out + ".log"}, *env_,
                 out + ".sh.log");
    *code = client.Wait(180);
    return ReadJson(out + ".json");
  }

  // A goal on `scene` through a simulated robot and a bridge (their extra private parameters),
  // in directory `run`; ferret_find_object's JSON result.
  nlohmann::json Search(const std::string& scene, const std::string& run,
                        const std::vector<std::string>& robot_extra,
                        const std::vector<std::string>& bridge_extra) {
    fs::create_directories(run + "/images");
    std::vector<std::string> robot_args = {Node("ferret_sim_robot"), "_scene:=" + Scene(scene),
                                           "_world_seed:=" + std::to_string(kSeed),
                                           "_target_images_dir:=" + run + "/images"};
    robot_args.insert(robot_args.end(), robot_extra.begin(), robot_extra.end());
    Child robot(Named(robot_args), *env_, run + "/robot.log");
    Child bridge(BridgeArgs(scene, bridge_extra), *env_, run + "/bridge.log");
    for (int i = 0; i < 100 && !fs::exists(run + "/images/target_0.png"); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    int code = -1;
    nlohmann::json found = FindObject(run + "/images", run + "/client", &code);
    EXPECT_EQ(code, 0) << ReadAll(run + "/client.log") << ReadAll(run + "/bridge.log");
    return found;
  }

  static std::string ShellJoin(const std::vector<std::string>& a) {
    std::string s;
    for (const std::string& x : a) s += "'" + x + "' ";
    return s;
  }

  static std::string* dir_;
  static std::vector<std::string>* env_;
  static Child* master_;
  static bool master_up_;
  FerretdProcess server_;
};

std::string* RosBridgeTest::dir_ = nullptr;
std::vector<std::string>* RosBridgeTest::env_ = nullptr;
Child* RosBridgeTest::master_ = nullptr;
bool RosBridgeTest::master_up_ = false;

TEST_F(RosBridgeTest, ASearchThroughRosTakesTheDirectClientsActionsAndItsBagReplaysThem) {
  const client::RemoteEpisodeResult direct = Direct("hidden_1");
  ASSERT_EQ(direct.outcome, sim::EpisodeOutcome::kFound);

  const std::string run = *dir_ + "/live";
  fs::create_directories(run + "/images");
  nlohmann::json found;
  {
    Child robot(
        Named({Node("ferret_sim_robot"), "_scene:=" + Scene("hidden_1"),
               "_world_seed:=" + std::to_string(kSeed), "_target_images_dir:=" + run + "/images",
               "_outcome_file:=" + run + "/outcome.json", "_bag:=" + run + "/episode.bag"}),
        *env_, run + "/robot.log");
    Child bridge(BridgeArgs("hidden_1"), *env_, run + "/bridge.log");
    for (int i = 0; i < 100 && !fs::exists(run + "/images/target_0.png"); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    int code = -1;
    found = FindObject(run + "/images", run + "/client", &code);
    EXPECT_EQ(code, 0) << ReadAll(run + "/client.log") << ReadAll(run + "/bridge.log");
    EXPECT_EQ(robot.Wait(10), 0) << ReadAll(run + "/robot.log");  // it exits when done
  }
  ASSERT_TRUE(found.is_object()) << ReadAll(run + "/client.json");
  EXPECT_EQ(found["status"], "found");
  EXPECT_EQ(found["actions"].get<std::vector<std::string>>(), direct.actions);
  EXPECT_EQ(found["steps"], direct.steps);
  const nlohmann::json outcome = ReadJson(run + "/outcome.json");
  ASSERT_TRUE(outcome.is_object()) << ReadAll(run + "/robot.log");
  EXPECT_EQ(outcome["outcome"], "found");
  EXPECT_EQ(outcome["actions"].get<std::vector<std::string>>(), direct.actions);

  // The bag to a fresh server and bridge: frames, tf, joints and the executive's reports as
  // recorded, at half speed.
  ASSERT_TRUE(fs::exists(run + "/episode.bag"));
  FerretdProcess replay_server;
  ASSERT_TRUE(replay_server.Start()) << replay_server.log();
  const std::string replay = *dir_ + "/replay";
  fs::create_directories(replay);
  std::vector<std::string> args = BridgeArgs("hidden_1");
  args[1] = "_server:=" + replay_server.address();
  Child bridge(args, *env_, replay + "/bridge.log");
  std::vector<std::string> client_args = {Node("ferret_find_object"), "--json", "--timeout", "120"};
  for (const auto& e : fs::directory_iterator(run + "/images")) {
    client_args.push_back(e.path().string());
  }
  Child client(
      {"sh", "-c",
       ShellJoin(client_args) + " > " + replay + "/client.json 2> " + replay + "/client.log"},
      *env_, replay + "/client.sh.log");
  // The goal must be active before playback: the bridge takes no frame before it.
  for (int i = 0;
       i < 600 && ReadAll(replay + "/client.log").find("goal active") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_NE(ReadAll(replay + "/client.log").find("goal active"), std::string::npos)
      << ReadAll(replay + "/bridge.log");
  Child play({"rosbag", "play", "-q", "-r", "0.5", run + "/episode.bag", "--topics", "/tf",
              "/joint_states", "/points", "/image", "/camera_info", "/action_done"},
             *env_, replay + "/play.log");
  EXPECT_EQ(client.Wait(120), 0) << ReadAll(replay + "/client.log")
                                 << ReadAll(replay + "/bridge.log")
                                 << ReadAll(replay + "/play.log");
  const nlohmann::json replayed = ReadJson(replay + "/client.json");
  ASSERT_TRUE(replayed.is_object()) << ReadAll(replay + "/client.json");
  EXPECT_EQ(replayed["status"], "found");
  EXPECT_EQ(replayed["actions"].get<std::vector<std::string>>(), direct.actions);
}

// A depth camera's robot: the bridge takes its 16UC1 images instead of clouds and sends them as
// they are; the search is the direct client's with depth frames, action for action.
TEST_F(RosBridgeTest, ADepthCameraRobotThroughRosTakesTheDirectClientsActions) {
  const client::RemoteEpisodeResult direct = Direct("hidden_1", client::FrameGeometry::kDepth16);
  ASSERT_EQ(direct.outcome, sim::EpisodeOutcome::kFound);
  const std::string run = *dir_ + "/depth";
  const nlohmann::json found = Search("hidden_1", run, {}, {"_depth_topic:=depth"});
  ASSERT_TRUE(found.is_object()) << ReadAll(run + "/client.json");
  EXPECT_EQ(found["status"], "found");
  EXPECT_EQ(found["actions"].get<std::vector<std::string>>(), direct.actions);
  EXPECT_EQ(found["steps"], direct.steps);
  EXPECT_NE(ReadAll(run + "/bridge.log").find("as the depth images from depth"), std::string::npos)
      << ReadAll(run + "/bridge.log");
}

// A robot whose joint states arrive 0.3 s after the frame they go with (drivers publish them on
// their own topic): each frame is paired with the joints at its stamp, not with the last ones
// received, and the search is the direct client's, action for action.
TEST_F(RosBridgeTest, JointStatesThatLagTheirFramesArePairedByStamp) {
  const client::RemoteEpisodeResult direct = Direct("hidden_1");
  ASSERT_EQ(direct.outcome, sim::EpisodeOutcome::kFound);
  // Only a head or lift move makes the joints of a frame differ from the last ones.
  ASSERT_TRUE(std::any_of(direct.actions.begin(), direct.actions.end(), [](const std::string& a) {
    return a.rfind("move_head", 0) == 0 || a.rfind("move_lift", 0) == 0;
  })) << ::testing::PrintToString(direct.actions);
  const std::string run = *dir_ + "/lag";
  const nlohmann::json found = Search("hidden_1", run, {"_joint_states_lag_seconds:=0.3"}, {});
  ASSERT_TRUE(found.is_object()) << ReadAll(run + "/client.json");
  EXPECT_EQ(found["status"], "found");
  EXPECT_EQ(found["actions"].get<std::vector<std::string>>(), direct.actions);
}

// A robot whose tf has no map frame: each frame is skipped, the third in a row aborts the goal
// with the reason, the session is closed, and the node serves the next goal.
TEST_F(RosBridgeTest, AMissingTransformAbortsTheGoalNamingIt) {
  const std::string run = *dir_ + "/no_map";
  fs::create_directories(run + "/images");
  Child robot(Named({Node("ferret_sim_robot"), "_scene:=" + Scene("hidden_1"), "_map_frame:=odom",
                     "_target_images_dir:=" + run + "/images"}),
              *env_, run + "/robot.log");
  Child bridge(BridgeArgs("hidden_1", {"_tf_timeout_seconds:=0.5"}), *env_, run + "/bridge.log");
  for (int i = 0; i < 100 && !fs::exists(run + "/images/target_0.png"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  for (int attempt = 0; attempt < 2; ++attempt) {
    int code = -1;
    const nlohmann::json r =
        FindObject(run + "/images", run + "/client" + std::to_string(attempt), &code);
    EXPECT_EQ(code, 2);
    ASSERT_TRUE(r.is_object()) << ReadAll(run + "/bridge.log");
    EXPECT_EQ(r["status"], "failed");
    EXPECT_NE(r["message"].get<std::string>().find("map"), std::string::npos) << r.dump();
    EXPECT_EQ(r["steps"], 0);
  }
  // Each goal skipped two frames before it gave up on the third.
  const std::string log = ReadAll(run + "/bridge.log");
  EXPECT_NE(log.find("skipped (2 of 3 in a row)"), std::string::npos) << log;
}

// A goal with no robot publishing: cancelled by the sender, the bridge closes its session and
// answers "preempted", and serves the next goal.
TEST_F(RosBridgeTest, ACancelledGoalIsPreemptedAndItsSessionClosed) {
  const std::string run = *dir_ + "/cancel";
  fs::create_directories(run + "/images");
  Child bridge(BridgeArgs("hidden_1"), *env_, run + "/bridge.log");
  for (int attempt = 0; attempt < 2; ++attempt) {
    int code = -1;
    const nlohmann::json r =
        FindObject(run + "/images", run + "/client" + std::to_string(attempt), &code, "3");
    EXPECT_EQ(code, 2);
    ASSERT_TRUE(r.is_object()) << ReadAll(run + "/client" + std::to_string(attempt) + ".log")
                               << ReadAll(run + "/bridge.log");
    EXPECT_EQ(r["status"], "preempted");
    auto stub = server_.Stub();
    grpc::ClientContext context;
    v1::GetSessionRequest request;
    request.set_session_id(r["session_id"].get<std::string>());
    v1::Session session;
    ASSERT_TRUE(stub->GetSession(&context, request, &session).ok());
    EXPECT_EQ(session.state(), v1::SESSION_STATE_CLOSED);
  }
}

// Python robots: the example goal sender (actionlib in Python) finds the target through the
// bridge, and the example executive reports an action it is given, both on the generated
// Python messages.
TEST_F(RosBridgeTest, PythonSendsTheGoalAndExecutesTheActions) {
  const client::RemoteEpisodeResult direct = Direct("table_4");
  const std::string run = *dir_ + "/python";
  fs::create_directories(run + "/images");
  std::vector<std::string> env = *env_;
  env.push_back(std::string("PYTHONPATH=") + FERRET_ROS_PYTHONPATH);
  const std::string examples = std::string(FERRET_SOURCE_DIR) + "/client/ros/examples/";
  {
    Child robot(
        Named({Node("ferret_sim_robot"), "_scene:=" + Scene("table_4"),
               "_world_seed:=" + std::to_string(kSeed), "_target_images_dir:=" + run + "/images"}),
        *env_, run + "/robot.log");
    Child bridge(BridgeArgs("table_4"), *env_, run + "/bridge.log");
    for (int i = 0; i < 100 && !fs::exists(run + "/images/target_0.png"); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    std::string images;
    for (const auto& e : fs::directory_iterator(run + "/images")) images += e.path().string() + " ";
    Child sender({"sh", "-c",
                  "/usr/bin/python3 " + examples + "find_object_example.py " + images + " > " +
                      run + "/sender.json 2> " + run + "/sender.log"},
                 env, run + "/sender.sh.log");
    EXPECT_EQ(sender.Wait(120), 0) << ReadAll(run + "/sender.log") << ReadAll(run + "/bridge.log");
  }
  const nlohmann::json found = ReadJson(run + "/sender.json");
  ASSERT_TRUE(found.is_object()) << ReadAll(run + "/sender.log");
  EXPECT_EQ(found["status"], "found");
  EXPECT_EQ(found["steps"], direct.steps);

  Child executive({"/usr/bin/python3", examples + "executive_example.py"}, env,
                  run + "/executive.log");
  Child echo({"rostopic", "echo", "-n", "1", "/action_done"}, env, run + "/echo.log");
  std::this_thread::sleep_for(std::chrono::seconds(2));  // both subscribed
  Child publish({"rostopic", "pub", "-1", "/planned_action", "ferret_msgs/PlannedAction",
                 "{action_id: 5, kind: 1, name: 'move_base front'}"},
                env, run + "/publish.log");
  EXPECT_EQ(echo.Wait(30), 0) << ReadAll(run + "/echo.log") << ReadAll(run + "/executive.log")
                              << ReadAll(run + "/publish.log");
  const std::string report = ReadAll(run + "/echo.log");
  EXPECT_NE(report.find("action_id: 5"), std::string::npos) << report;
  EXPECT_NE(report.find("outcome: 1"), std::string::npos) << report;  // SUCCEEDED
}

}  // namespace
}  // namespace ferret::testing
