// End-to-end tests of ferretd: a real server process on loopback with its SQLite store, driven
// through the client library as a robot would.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <thread>

#include <sqlite3.h>

#include <fmt/format.h>
#include <grpcpp/create_channel.h>
#include <gtest/gtest.h>

#include "client/connection.h"
#include "client/convert/scene_convert.h"
#include "client/robot_session.h"
#include "client/sensor_frame_packing.h"
#include "client/sim/remote_episode.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "sim/scene_yaml.h"
#include "tests/server/integration/ferretd_process.h"
#include "tests/server/integration/rpc_helpers.h"

namespace ferret::testing {
namespace {

namespace os = planner::object_search;
using client::FrameGeometry;
using client::RemoteEpisode;
using client::RemoteEpisodeOptions;

// Replaces the observation's data with a well-formed 4x2 sensor frame (camera pose in the base
// frame, intrinsics of its size) for a test to spoil one part of.
v1::SensorFrame* SmallFrame(v1::Observation& o) {
  v1::SensorFrame* f = o.mutable_sensor_frame();
  std::vector<Eigen::Vector3f> points(8, Eigen::Vector3f(0.1f, 0.0f, 1.0f));
  *f->mutable_cloud() = client::PackXyzOrganized(points, 4, 2);
  f->mutable_intrinsics()->set_width(4);
  f->mutable_intrinsics()->set_height(2);
  f->mutable_intrinsics()->set_fx(4.0);
  f->mutable_intrinsics()->set_fy(4.0);
  f->mutable_intrinsics()->set_cx(1.5);
  f->mutable_intrinsics()->set_cy(0.5);
  f->mutable_camera_pose()->mutable_position()->set_z(1.1);
  f->mutable_camera_pose()->mutable_orientation()->set_w(1.0);
  return f;
}

class FerretdTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(server_.Start()) << server_.log(); }
  // A sensor-level episode run whole, then again with the server killed after two steps: the
  // restarted one takes the same actions.
  void ExpectSensorEpisodeAcrossARestart(FrameGeometry geometry);
  FerretdProcess server_;
};

TEST_F(FerretdTest, SimulatedRobotFindsTheTarget) {
  auto stub = server_.Stub();
  auto episode = RemoteEpisode::Start(stub.get(), LoadScene("hidden_1"), Deterministic(3, 2000));
  ASSERT_TRUE(episode.ok()) << episode.status();
  ASSERT_TRUE((*episode)->Run().ok());
  const auto& r = (*episode)->result();
  EXPECT_EQ(r.outcome, sim::EpisodeOutcome::kFound) << ::testing::PrintToString(r.actions);
  EXPECT_GT(r.steps, 1);
  // The budget covers the belief update too; the reply says how long it took.
  EXPECT_GT((*episode)->last_reply().stats().belief_update_seconds(), 0.0);
  EXPECT_GT(r.update_seconds_total, 0.0);
  const v1::Session s = GetSession(*stub, r.session_id);
  EXPECT_EQ(s.state(), v1::SESSION_STATE_DONE);
  EXPECT_EQ(s.outcome(), v1::SESSION_OUTCOME_DECLARED);
  EXPECT_EQ(s.steps(), static_cast<std::uint32_t>(r.steps));
  EXPECT_EQ(s.next_sequence(), static_cast<std::uint64_t>(r.steps) + 1);
  // A done session refuses further observations but still answers a resend of its last one.
  v1::StepReply reply;
  EXPECT_EQ(
      Step(*stub, r.session_id, s.next_sequence(), FirstObservation(LoadScene("hidden_1")), &reply)
          .error_code(),
      grpc::StatusCode::FAILED_PRECONDITION);
}

TEST_F(FerretdTest, ResentObservationGetsTheStoredAnswer) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*stub, scene, 11);
  const v1::Observation o = FirstObservation(scene);
  v1::StepReply first, again;
  ASSERT_TRUE(Step(*stub, s.id(), 1, o, &first).ok());
  EXPECT_FALSE(first.replayed());
  ASSERT_TRUE(Step(*stub, s.id(), 1, o, &again).ok());
  EXPECT_TRUE(again.replayed());
  EXPECT_EQ(again.action().SerializeAsString(), first.action().SerializeAsString());
  EXPECT_EQ(GetSession(*stub, s.id()).steps(), 1u);

  // Out of order: ABORTED with the expected sequence in the details.
  v1::StepReply ignored;
  const grpc::Status ahead = Step(*stub, s.id(), 5, o, &ignored);
  ASSERT_EQ(ahead.error_code(), grpc::StatusCode::ABORTED);
  v1::StepError details;
  ASSERT_TRUE(details.ParseFromString(ahead.error_details()));
  EXPECT_EQ(details.expected_sequence(), 2u);
}

TEST_F(FerretdTest, BadInputIsRefusedAndChangesNothing) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session reference = CreateSession(*stub, scene, 21);
  const v1::Session tested = CreateSession(*stub, scene, 21);
  const v1::Observation good = FirstObservation(scene);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* name;
    std::function<void(v1::Observation&)> spoil;
    grpc::StatusCode code;
  };
  const Case cases[] = {
      {"NaN base pose", [&](auto& o) { o.mutable_robot()->mutable_base_pose()->set_x(nan); },
       grpc::INVALID_ARGUMENT},
      {"infinite head pan",
       [](auto& o) { o.mutable_robot()->set_head_pan(std::numeric_limits<double>::infinity()); },
       grpc::INVALID_ARGUMENT},
      {"base pose far from every stand-off pose",
       [](auto& o) { o.mutable_robot()->mutable_base_pose()->set_x(40.0); },
       grpc::INVALID_ARGUMENT},
      {"NaN box",
       [&](auto& o) {
         o.mutable_measurements()->mutable_objects(0)->mutable_box()->mutable_center()->set_z(nan);
       },
       grpc::INVALID_ARGUMENT},
      {"zero extent",
       [](auto& o) {
         o.mutable_measurements()->mutable_objects(0)->mutable_box()->mutable_extents()->set_x(0);
       },
       grpc::INVALID_ARGUMENT},
      {"probability above 1",
       [](auto& o) {
         o.mutable_measurements()->mutable_objects(0)->set_detection_probability(1.5);
       },
       grpc::INVALID_ARGUMENT},
      {"octant mask wider than 8 bits",
       [](auto& o) { o.mutable_measurements()->mutable_objects(0)->set_visible_octants(0x1FF); },
       grpc::INVALID_ARGUMENT},
      {"too many objects",
       [](auto& o) {
         for (int i = 0; i < 300; ++i) {
           *o.mutable_measurements()->add_objects() = o.measurements().objects(0);
         }
       },
       grpc::INVALID_ARGUMENT},
      {"no camera pose", [](auto& o) { o.mutable_measurements()->clear_camera_pose_in_map(); },
       grpc::INVALID_ARGUMENT},
      {"neither measurements nor a frame", [](auto& o) { o.clear_measurements(); },
       grpc::INVALID_ARGUMENT},
      {"a sensor frame with an empty cloud",
       [](auto& o) { o.mutable_sensor_frame()->mutable_cloud(); }, grpc::INVALID_ARGUMENT},
      {"a sensor frame whose cloud disagrees with its encoding",
       [](auto& o) {
         auto* c = o.mutable_sensor_frame()->mutable_cloud();
         c->set_encoding(v1::PointCloud::ENCODING_XYZ_F32);
         c->set_width(4);
         c->set_height(2);
         c->set_data(std::string(std::size_t{12} * 7, '\0'));
       },
       grpc::INVALID_ARGUMENT},
      {"a sensor frame with an undecodable image",
       [](auto& o) {
         SmallFrame(o)->mutable_image()->set_encoding(v1::Image::ENCODING_PNG);
         o.mutable_sensor_frame()->mutable_image()->set_data("not a png");
       },
       grpc::INVALID_ARGUMENT},
      {"a sensor frame whose image is not the cloud's size",
       [](auto& o) {
         v1::Image* im = SmallFrame(o)->mutable_image();
         im->set_encoding(v1::Image::ENCODING_MONO8);
         im->set_width(3);
         im->set_height(2);
         im->set_data(std::string(6, '\x40'));
       },
       grpc::INVALID_ARGUMENT},
      {"a sensor frame with a camera pose that is no rotation",
       [](auto& o) { SmallFrame(o)->mutable_camera_pose()->mutable_orientation()->set_w(3.0); },
       grpc::INVALID_ARGUMENT},
      {"unknown last action id", [](auto& o) { o.mutable_robot()->set_last_action_id(77); },
       grpc::INVALID_ARGUMENT},
  };
  ASSERT_GT(good.measurements().objects_size(), 0);
  for (const Case& c : cases) {
    v1::Observation bad = good;
    c.spoil(bad);
    v1::StepReply reply;
    EXPECT_EQ(Step(*stub, tested.id(), 1, bad, &reply).error_code(), c.code) << c.name;
  }
  v1::PlanningBudget negative;
  negative.set_seconds(-1.0);
  v1::PlanningBudget huge;
  huge.set_simulations(1'000'000'000);
  v1::StepReply reply;
  EXPECT_EQ(Step(*stub, tested.id(), 1, good, &reply, negative).error_code(),
            grpc::INVALID_ARGUMENT);
  EXPECT_EQ(Step(*stub, tested.id(), 1, good, &reply, huge).error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_EQ(Step(*stub, "s-unknown", 1, good, &reply).error_code(), grpc::NOT_FOUND);
  EXPECT_EQ(GetSession(*stub, tested.id()).steps(), 0u);

  // After all that, the session steps exactly like an untouched one with the same seed.
  v1::StepReply expected, got;
  ASSERT_TRUE(Step(*stub, reference.id(), 1, good, &expected).ok());
  ASSERT_TRUE(Step(*stub, tested.id(), 1, good, &got).ok());
  EXPECT_EQ(got.action().SerializeAsString(), expected.action().SerializeAsString());
  EXPECT_EQ(got.stats().simulations_fresh(), expected.stats().simulations_fresh());
}

TEST_F(FerretdTest, BadSessionConfigsAreRefused) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_2");
  auto create = [&](const std::function<void(v1::SessionConfig&)>& spoil) {
    return CreateSpoiled(*stub, scene, spoil).error_code();
  };
  EXPECT_EQ(create([](auto& c) { c.clear_workspace(); }), grpc::INVALID_ARGUMENT);
  EXPECT_EQ(create([](auto& c) { c.mutable_robot()->set_name("hal9000"); }),
            grpc::INVALID_ARGUMENT);
  EXPECT_EQ(create([](auto& c) { c.mutable_planner_options()->set_discount(1.5); }),
            grpc::INVALID_ARGUMENT);
  EXPECT_EQ(create([](auto& c) { c.mutable_planner_options()->set_exploration(std::nan("")); }),
            grpc::INVALID_ARGUMENT);
  EXPECT_EQ(create([](auto& c) { c.mutable_workspace()->clear_base_poses(); }),
            grpc::INVALID_ARGUMENT);
  // One configuration: the planner would have no action after the first view (the session
  // ended at once, reported as its step limit).
  EXPECT_EQ(create([](auto& c) {
              v1::Workspace* w = c.mutable_workspace();
              w->mutable_base_poses()->DeleteSubrange(1, w->base_poses_size() - 1);
              w->mutable_head_presets()->DeleteSubrange(1, w->head_presets_size() - 1);
              w->mutable_lift_levels()->DeleteSubrange(1, w->lift_levels_size() - 1);
              w->set_initial_base_pose(0);
              w->set_initial_head_preset(0);
              w->set_initial_lift_level(0);
            }),
            grpc::INVALID_ARGUMENT);
  // More configurations than the planner's state holds: once a remote crash at the first Step.
  EXPECT_EQ(create([](auto& c) {
              for (int i = 0; i < 300; ++i) {
                *c.mutable_workspace()->add_base_poses() = c.workspace().base_poses(0);
              }
            }),
            grpc::INVALID_ARGUMENT);
  // A 160 x 160 m workspace at 2 cm: 64 million cells.
  EXPECT_EQ(create([](auto& c) {
              c.mutable_workspace()->mutable_bounds()->mutable_max()->set_x(160.0);
              c.mutable_workspace()->mutable_bounds()->mutable_max()->set_y(160.0);
            }),
            grpc::INVALID_ARGUMENT);
  EXPECT_EQ(create([](auto& c) {
              c.mutable_workspace()->mutable_furniture(0)->set_board_thickness(std::nan(""));
            }),
            grpc::INVALID_ARGUMENT);
  EXPECT_EQ(create([](auto& c) {
              c.mutable_workspace()->mutable_furniture(0)->set_board_thickness(-0.02);
            }),
            grpc::INVALID_ARGUMENT);
  EXPECT_EQ(create([](auto& c) { c.mutable_planner_options()->set_node_budget(1ULL << 40); }),
            grpc::RESOURCE_EXHAUSTED);
  EXPECT_EQ(create([](auto& c) { c.mutable_planner_options()->set_threads(64); }),
            grpc::RESOURCE_EXHAUSTED);
  EXPECT_EQ(create([](auto& c) { c.mutable_planner_options()->set_history_budget_bytes(1000); }),
            grpc::INVALID_ARGUMENT);
}

// max_history_bytes: a session that names no history budget gets its share, one that asks for
// more than the server allows is refused.
TEST(FerretdLimitsTest, HistoryBudgetFollowsTheServersLimit) {
  const std::string config = ::testing::TempDir() + "/ferretd-history.yaml";
  std::ofstream(config) << "max_history_bytes: 50331648\n";  // 48 MiB per session
  FerretdProcess server({"--config", config});
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const sim::Scene scene = LoadScene("table_2");
  auto create = [&](std::uint64_t bytes, std::uint32_t threads, v1::Session* s) {
    grpc::ClientContext ctx;
    v1::CreateSessionRequest request;
    *request.mutable_config() = client::SessionConfigFor(scene);
    request.mutable_config()->mutable_planner_options()->set_history_budget_bytes(bytes);
    request.mutable_config()->mutable_planner_options()->set_threads(threads);
    return stub->CreateSession(&ctx, request, s).error_code();
  };
  v1::Session s;
  // The planner's default (32 MiB per search thread) where the limit leaves room for it, the
  // limit's share where it does not; a budget named beyond the limit is refused.
  ASSERT_EQ(create(0, 1, &s), grpc::OK);
  EXPECT_EQ(s.config().planner_options().history_budget_bytes(), 32u << 20);
  ASSERT_EQ(create(0, 2, &s), grpc::OK);
  EXPECT_EQ(s.config().planner_options().history_budget_bytes(), 24u << 20);
  ASSERT_EQ(create(16u << 20, 1, &s), grpc::OK);
  EXPECT_EQ(s.config().planner_options().history_budget_bytes(), 16u << 20);
  EXPECT_EQ(create(30u << 20, 2, &s), grpc::RESOURCE_EXHAUSTED);
}

// A second server on the same store would restore its sessions and answer their sequence
// numbers too: it must refuse to start, naming the first.
TEST_F(FerretdTest, ASecondServerOnTheSameStoreRefusesToStart) {
  std::string output;
  const int code =
      FerretdProcess::RunToExit({"--listen", "127.0.0.1:0", "--store", server_.store()}, &output);
  EXPECT_EQ(code, 2) << output;
  EXPECT_NE(output.find("is in use by another ferretd (pid "), std::string::npos) << output;
  // The first one goes on serving.
  grpc::ClientContext ctx;
  v1::ListSessionsRequest request;
  v1::ListSessionsResponse response;
  EXPECT_TRUE(server_.Stub()->ListSessions(&ctx, request, &response).ok());
}

TEST_F(FerretdTest, CreateWithARequestIdIsIdempotent) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_2");
  auto create = [&](double discount, v1::Session* out) {
    grpc::ClientContext ctx;
    v1::CreateSessionRequest request;
    *request.mutable_config() = client::SessionConfigFor(scene);
    request.mutable_config()->mutable_planner_options()->set_discount(discount);
    request.set_request_id("robot-7/episode-1");
    return stub->CreateSession(&ctx, request, out);
  };
  v1::Session a, b, c;
  ASSERT_TRUE(create(0.95, &a).ok());
  ASSERT_TRUE(create(0.95, &b).ok());
  EXPECT_EQ(a.id(), b.id());
  EXPECT_EQ(create(0.9, &c).error_code(), grpc::ALREADY_EXISTS);
}

// Labels are a map, whose serialized order varies between equal messages: a retry with the
// same 30 labels once got ALREADY_EXISTS "with another config".
TEST_F(FerretdTest, ARetryWithManyLabelsGetsTheSameSession) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_2");
  auto create = [&](v1::Session* out) {
    grpc::ClientContext ctx;
    v1::CreateSessionRequest request;
    *request.mutable_config() = client::SessionConfigFor(scene);
    for (int i = 0; i < 30; ++i) {
      (*request.mutable_config()->mutable_labels())[fmt::format("label-{}", i)] =
          fmt::format("value {}", i);
    }
    request.set_request_id("robot-8/episode-1");
    return stub->CreateSession(&ctx, request, out);
  };
  v1::Session first;
  ASSERT_TRUE(create(&first).ok());
  for (int retry = 0; retry < 5; ++retry) {
    v1::Session again;
    const grpc::Status st = create(&again);
    ASSERT_TRUE(st.ok()) << retry << ": " << st.error_message();
    EXPECT_EQ(again.id(), first.id());
  }
}

TEST_F(FerretdTest, KilledServerResumesTheEpisodeWhereItStood) {
  const sim::Scene scene = LoadScene("hidden_2");
  // The reference: one uninterrupted episode.
  std::vector<std::string> expected;
  {
    auto stub = server_.Stub();
    auto e = RemoteEpisode::Start(stub.get(), scene, Deterministic(5));
    ASSERT_TRUE(e.ok());
    ASSERT_TRUE((*e)->Run().ok());
    expected = (*e)->result().actions;
  }
  ASSERT_GE(expected.size(), 3u) << "the scene must take a few steps for the test to mean much";

  // The same episode, with the server killed (no drain) after two steps and restarted.
  auto stub = server_.Stub();
  auto e = RemoteEpisode::Start(stub.get(), scene, Deterministic(5));
  ASSERT_TRUE(e.ok());
  for (int i = 0; i < 2; ++i) ASSERT_TRUE((*e)->Advance().ok());
  server_.Kill();
  ASSERT_TRUE(server_.Start()) << server_.log();
  EXPECT_NE(server_.log().find("sessions restored"), std::string::npos);
  auto stub2 = server_.Stub();
  ASSERT_TRUE((*e)->Reconnect(stub2.get()).ok());
  ASSERT_TRUE((*e)->Run().ok());
  EXPECT_EQ((*e)->result().actions, expected);
  const v1::Session s = GetSession(*stub2, (*e)->result().session_id);
  EXPECT_EQ(s.steps(), expected.size());
  EXPECT_EQ(s.state(), v1::SESSION_STATE_DONE);
}

// The sensor-level robot: rendered RGB-D frames, perception in the server. The server is
// killed after two steps; the restarted one continues with the stored perception state (fused
// map, tracks), so the episode takes the same actions as an uninterrupted one.
TEST_F(FerretdTest, SensorLevelRobotFindsTheTargetAcrossARestart) {
  ExpectSensorEpisodeAcrossARestart(FrameGeometry::kCloud);
}

// The same with the frames' geometry sent as 16-bit depth images: back-projected by the
// server, stored as the robot sent them, and back-projected alike on restore.
TEST_F(FerretdTest, DepthImageRobotFindsTheTargetAcrossARestart) {
  ExpectSensorEpisodeAcrossARestart(FrameGeometry::kDepth16);
}

void FerretdTest::ExpectSensorEpisodeAcrossARestart(FrameGeometry geometry) {
  const sim::Scene scene = LoadScene("hidden_1");
  RemoteEpisodeOptions options = Deterministic(1, 2000);
  options.sensor_frames = true;
  options.frame_geometry = geometry;
  options.localization_sd = 0.01;
  options.localization_yaw_sd = 0.01;
  std::vector<std::string> expected;
  {
    auto stub = server_.Stub();
    auto e = RemoteEpisode::Start(stub.get(), scene, options);
    ASSERT_TRUE(e.ok()) << e.status();
    ASSERT_TRUE((*e)->Run().ok());
    EXPECT_EQ((*e)->result().outcome, sim::EpisodeOutcome::kFound)
        << ::testing::PrintToString((*e)->result().actions);
    EXPECT_GT((*e)->last_reply().stats().perception_seconds(), 0.0);
    EXPECT_GE((*e)->last_reply().belief().objects(), 4u);  // the cup and the three boxes
    expected = (*e)->result().actions;
  }
  ASSERT_GE(expected.size(), 3u);
  auto stub = server_.Stub();
  auto e = RemoteEpisode::Start(stub.get(), scene, options);
  ASSERT_TRUE(e.ok());
  for (int i = 0; i < 2; ++i) ASSERT_TRUE((*e)->Advance().ok());
  server_.Kill();
  ASSERT_TRUE(server_.Start()) << server_.log();
  auto stub2 = server_.Stub();
  ASSERT_TRUE((*e)->Reconnect(stub2.get()).ok());
  const absl::Status rest = (*e)->Run();
  ASSERT_TRUE(rest.ok()) << rest << "\n" << server_.log();
  EXPECT_EQ((*e)->result().actions, expected);
}

TEST_F(FerretdTest, AnswerLostOnACutStreamIsReplayed) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*stub, scene, 31);
  auto session = client::RobotSession::Attach(stub.get(), s.id());
  ASSERT_TRUE(session.ok());
  const v1::Observation o = FirstObservation(scene);
  ASSERT_TRUE((*session)->SendAndDrop(o).ok());
  EXPECT_EQ(GetSession(*stub, s.id()).steps(), 1u);  // the server did step
  auto reply = (*session)->Step(o);                  // the robot resends the same sequence
  ASSERT_TRUE(reply.ok()) << reply.status();
  EXPECT_TRUE(reply->replayed());
  EXPECT_EQ(reply->sequence(), 1u);
  EXPECT_EQ(GetSession(*stub, s.id()).steps(), 1u);  // and did not step twice
  EXPECT_EQ((*session)->next_sequence(), 2u);
}

TEST_F(FerretdTest, AStepPastTheRobotsTimeoutIsCancelledAndTheNextOneIsAnswered) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*stub, scene, 32);
  client::RobotSessionOptions options;
  options.step_timeout_seconds = 0.3;
  options.max_reconnects = 0;
  auto session = client::RobotSession::Attach(stub.get(), s.id(), options);
  ASSERT_TRUE(session.ok());
  const v1::Observation o = FirstObservation(scene);
  v1::PlanningBudget slow;
  slow.set_seconds(3.0);
  const auto start = std::chrono::steady_clock::now();
  auto late = (*session)->Step(o, slow);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(late.ok());
  EXPECT_EQ(late.status().code(), absl::StatusCode::kUnavailable) << late.status();
  EXPECT_LT(waited, 2.5);  // cancelled at the timeout, not after the planning
  // The same session, a budget inside the timeout: answered on a new stream (the server
  // either planned the cancelled step or not; the sequence number sorts it out).
  v1::PlanningBudget quick;
  quick.set_simulations(200);
  auto reply = (*session)->Step(o, quick);
  ASSERT_TRUE(reply.ok()) << reply.status();
  EXPECT_EQ(reply->sequence(), 1u);
  EXPECT_EQ(GetSession(*stub, s.id()).steps(), 1u);
}

TEST_F(FerretdTest, SixteenConcurrentSessionsFinish) {
  const char* scenes[] = {"table_2", "table_4", "hidden_1", "hidden_2"};
  std::atomic<int> finished{0};
  std::vector<std::string> errors(16);
  std::vector<std::thread> robots;
  robots.reserve(16);
  for (int i = 0; i < 16; ++i) {
    robots.emplace_back([&, i] {
      auto stub = server_.Stub();
      RemoteEpisodeOptions o;
      o.budget.set_seconds(0.1);
      o.world_seed = static_cast<std::uint64_t>(i) + 1;
      auto e = RemoteEpisode::Start(stub.get(), LoadScene(scenes[i % 4]), o);
      if (!e.ok()) {
        errors[static_cast<std::size_t>(i)] = std::string(e.status().message());
        return;
      }
      if (absl::Status s = (*e)->Run(); !s.ok()) {
        errors[static_cast<std::size_t>(i)] = std::string(s.message());
        return;
      }
      if ((*e)->result().outcome != sim::EpisodeOutcome::kRunning) ++finished;
    });
  }
  for (auto& t : robots) t.join();
  for (int i = 0; i < 16; ++i) EXPECT_EQ(errors[static_cast<std::size_t>(i)], "") << "robot " << i;
  EXPECT_EQ(finished.load(), 16);
}

TEST_F(FerretdTest, OperatorPausesOverridesAndWatches) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_4");
  const v1::Session s = CreateSession(*stub, scene, 41);

  std::vector<v1::SessionEvent> events;
  grpc::ClientContext watch_ctx;
  // A missing event fails the test instead of hanging it.
  watch_ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  v1::WatchSessionRequest watch;
  watch.set_session_id(s.id());
  auto reader = stub->WatchSession(&watch_ctx, watch);
  std::promise<void> subscribed;
  std::thread watcher([&] {
    v1::SessionEvent e;
    while (reader->Read(&e)) {
      events.push_back(e);
      if (events.size() == 1) subscribed.set_value();
      if (events.size() == 4) break;
    }
    if (events.empty()) subscribed.set_value();
  });
  // Changes made before the server has taken the watch are in its first (snapshot) event, not
  // events of their own: wait for it.
  subscribed.get_future().wait();

  auto call = [&](auto method, const std::string& id) {
    grpc::ClientContext ctx;
    typename std::remove_reference_t<decltype(*std::declval<v1::PauseSessionRequest*>())> r;
    r.set_session_id(id);
    v1::Session out;
    return (stub.get()->*method)(&ctx, r, &out).error_code();
  };
  ASSERT_EQ(call(&v1::Ferret::Stub::PauseSession, s.id()), grpc::OK);
  v1::StepReply reply;
  const v1::Observation o = FirstObservation(scene);
  EXPECT_EQ(Step(*stub, s.id(), 1, o, &reply).error_code(), grpc::FAILED_PRECONDITION);
  grpc::ClientContext rctx;
  v1::ResumeSessionRequest resume;
  resume.set_session_id(s.id());
  v1::Session out;
  ASSERT_TRUE(stub->ResumeSession(&rctx, resume, &out).ok());

  // Override: the next reply moves the lift to level 0, whatever the planner thought.
  grpc::ClientContext octx;
  v1::OverrideNextActionRequest override_request;
  override_request.set_session_id(s.id());
  override_request.mutable_action()->mutable_move_lift()->set_index(0);
  ASSERT_TRUE(stub->OverrideNextAction(&octx, override_request, &out).ok());
  grpc::ClientContext bad_ctx;
  override_request.mutable_action()->mutable_remove_object()->set_object_id(999);
  EXPECT_EQ(stub->OverrideNextAction(&bad_ctx, override_request, &out).error_code(),
            grpc::INVALID_ARGUMENT);
  ASSERT_TRUE(Step(*stub, s.id(), 1, o, &reply).ok());
  EXPECT_TRUE(reply.action().overridden());
  ASSERT_TRUE(reply.action().has_move_lift());
  EXPECT_EQ(reply.action().move_lift().index(), 0u);

  watcher.join();
  ASSERT_EQ(events.size(), 4u);
  EXPECT_EQ(events[0].kind(), v1::SessionEvent::KIND_SNAPSHOT);
  EXPECT_EQ(events[1].kind(), v1::SessionEvent::KIND_STATE_CHANGED);
  EXPECT_EQ(events[1].session().state(), v1::SESSION_STATE_PAUSED);
  EXPECT_EQ(events[2].kind(), v1::SessionEvent::KIND_STATE_CHANGED);
  EXPECT_EQ(events[3].kind(), v1::SessionEvent::KIND_STEP);
  EXPECT_EQ(events[3].step().sequence(), 1u);
  watch_ctx.TryCancel();

  // The belief, with its heat map, and the stats that counted all this.
  grpc::ClientContext bctx;
  v1::GetBeliefRequest belief_request;
  belief_request.set_session_id(s.id());
  belief_request.set_include_png(true);
  v1::Belief belief;
  ASSERT_TRUE(stub->GetBelief(&bctx, belief_request, &belief).ok());
  EXPECT_EQ(belief.sequence(), 1u);
  EXPECT_GT(belief.objects_size(), 0);
  EXPECT_EQ(belief.grid().probabilities().size(),
            std::size_t{belief.grid().rows()} * belief.grid().cols() * 4);
  EXPECT_EQ(belief.grid().png().substr(1, 3), "PNG");
  // The table top is the one support level; its log-odds stay home unless asked for.
  ASSERT_EQ(belief.grid().levels_size(), 1);
  EXPECT_EQ(belief.grid().levels(0).probabilities(), belief.grid().probabilities());
  EXPECT_TRUE(belief.grid().levels(0).log_odds().empty());
  EXPECT_TRUE(belief.grid().log_odds().empty());
  grpc::ClientContext sctx;
  v1::ServerStats stats;
  ASSERT_TRUE(stub->GetServerStats(&sctx, {}, &stats).ok());
  EXPECT_GE(stats.rpc().at("Step").count(), 2u);
  EXPECT_EQ(stats.rpc().at("Step").errors(), 1u);
  EXPECT_GE(stats.planning().count(), 1u);
  // What the server adds to each planned step, as its own series.
  ASSERT_TRUE(stats.rpc().contains("step_overhead"));
  EXPECT_GE(stats.rpc().at("step_overhead").count(), 1u);
  EXPECT_GT(stats.resident_bytes(), 0u);

  // Closed, the session keeps only what describes it: a watch that comes now gets one snapshot
  // with its last step (kept serialized) and ends; its belief is gone.
  grpc::ClientContext cctx;
  v1::CloseSessionRequest close;
  close.set_session_id(s.id());
  ASSERT_TRUE(stub->CloseSession(&cctx, close, &out).ok());
  grpc::ClientContext late_ctx;
  late_ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto late = stub->WatchSession(&late_ctx, watch);
  std::vector<v1::SessionEvent> after_close;
  for (v1::SessionEvent e; late->Read(&e);) after_close.push_back(e);
  EXPECT_TRUE(late->Finish().ok());
  ASSERT_EQ(after_close.size(), 1u);
  EXPECT_EQ(after_close[0].kind(), v1::SessionEvent::KIND_SNAPSHOT);
  EXPECT_EQ(after_close[0].session().state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(after_close[0].step().sequence(), 1u);
  EXPECT_TRUE(after_close[0].step().action().overridden());
  grpc::ClientContext gone_ctx;
  EXPECT_EQ(stub->GetBelief(&gone_ctx, belief_request, &belief).error_code(),
            grpc::FAILED_PRECONDITION);
}

TEST_F(FerretdTest, ListsPageByPageAndCloses) {
  auto stub = server_.Stub();
  const sim::Scene scene = LoadScene("table_2");
  std::vector<std::string> ids;
  ids.reserve(3);
  for (int i = 0; i < 3; ++i) ids.push_back(CreateSession(*stub, scene, 50 + i).id());
  grpc::ClientContext c1;
  v1::ListSessionsRequest request;
  request.set_page_size(2);
  v1::ListSessionsResponse page1, page2;
  ASSERT_TRUE(stub->ListSessions(&c1, request, &page1).ok());
  ASSERT_EQ(page1.sessions_size(), 2);
  EXPECT_EQ(page1.sessions(0).id(), ids[0]);
  ASSERT_FALSE(page1.next_page_token().empty());
  request.set_page_token(page1.next_page_token());
  grpc::ClientContext c2;
  ASSERT_TRUE(stub->ListSessions(&c2, request, &page2).ok());
  ASSERT_EQ(page2.sessions_size(), 1);
  EXPECT_EQ(page2.sessions(0).id(), ids[2]);
  EXPECT_TRUE(page2.next_page_token().empty());

  grpc::ClientContext c3;
  v1::CloseSessionRequest close;
  close.set_session_id(ids[1]);
  v1::Session closed;
  ASSERT_TRUE(stub->CloseSession(&c3, close, &closed).ok());
  EXPECT_EQ(closed.state(), v1::SESSION_STATE_CLOSED);
  v1::StepReply reply;
  EXPECT_EQ(Step(*stub, ids[1], 1, FirstObservation(scene), &reply).error_code(),
            grpc::FAILED_PRECONDITION);
  grpc::ClientContext c4;
  v1::ListSessionsRequest all;
  v1::ListSessionsResponse open;
  ASSERT_TRUE(stub->ListSessions(&c4, all, &open).ok());
  EXPECT_EQ(open.sessions_size(), 2);  // closed ones only with include_closed
}

TEST_F(FerretdTest, HealthServiceServesAndSigtermDrains) {
  auto health = grpc::health::v1::Health::NewStub(server_.Channel());
  grpc::ClientContext ctx;
  grpc::health::v1::HealthCheckResponse response;
  ASSERT_TRUE(health->Check(&ctx, {}, &response).ok());
  EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING);

  // A session left open after a few steps (snapshots may still be deferred).
  auto stub = server_.Stub();
  auto e = RemoteEpisode::Start(stub.get(), LoadScene("hidden_1"), Deterministic(2));
  ASSERT_TRUE(e.ok());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE((*e)->Advance().ok());
  // And one planning for a second when the signal comes: it gets its answer.
  RemoteEpisodeOptions slow = Deterministic(3);
  slow.budget.Clear();
  slow.budget.set_seconds(1.0);
  auto busy = RemoteEpisode::Start(stub.get(), LoadScene("table_4"), slow);
  ASSERT_TRUE(busy.ok());
  auto in_flight = std::async(std::launch::async, [&] { return (*busy)->Advance(); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(server_.Terminate(), 0);
  const absl::StatusOr<bool> answered = in_flight.get();
  EXPECT_TRUE(answered.ok()) << answered.status();
  EXPECT_NE(server_.log().find("ferretd stopped"), std::string::npos) << server_.log();

  // Draining stored the snapshot after the last step: a restart re-executes nothing.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(server_.store().c_str(), &db, SQLITE_OPEN_READONLY, nullptr),
            SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db,
                               "SELECT (SELECT sequence FROM snapshots WHERE session_id = ?1), "
                               "(SELECT MAX(sequence) FROM steps WHERE session_id = ?1)",
                               -1, &st, nullptr),
            SQLITE_OK);
  const std::string id = (*e)->result().session_id;
  sqlite3_bind_text(st, 1, id.c_str(), -1, SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int64(st, 1), 3);
  EXPECT_EQ(sqlite3_column_int64(st, 0), 3);
  sqlite3_finalize(st);
  sqlite3_close(db);
}

TEST(FerretdAuthTest, TokensSeparateRobotsAndLetOperatorsSeeAll) {
  const std::string dir = ::testing::TempDir();
  const std::string tokens = dir + "/ferret-tokens.txt";
  std::ofstream(tokens) << "# role name token\nrobot robot-a tok-a\nrobot robot-b tok-b\n"
                           "operator alice tok-op\n";
  FerretdProcess server({"--token-file", tokens});
  ASSERT_TRUE(server.Start()) << server.log();
  auto stub = server.Stub();
  const sim::Scene scene = LoadScene("table_2");

  grpc::ClientContext anonymous;
  v1::CreateSessionRequest request;
  *request.mutable_config() = client::SessionConfigFor(scene);
  v1::Session s;
  EXPECT_EQ(stub->CreateSession(&anonymous, request, &s).error_code(), grpc::UNAUTHENTICATED);
  grpc::ClientContext wrong;
  wrong.AddMetadata("authorization", "Bearer nope");
  EXPECT_EQ(stub->CreateSession(&wrong, request, &s).error_code(), grpc::UNAUTHENTICATED);

  const v1::Session mine = CreateSession(*stub, scene, 1, "tok-a");
  EXPECT_EQ(mine.owner(), "robot-a");
  auto get = [&](const std::string& token) {
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer " + token);
    v1::GetSessionRequest r;
    r.set_session_id(mine.id());
    v1::Session out;
    return stub->GetSession(&ctx, r, &out).error_code();
  };
  EXPECT_EQ(get("tok-a"), grpc::OK);
  EXPECT_EQ(get("tok-b"), grpc::PERMISSION_DENIED);
  EXPECT_EQ(get("tok-op"), grpc::OK);
  grpc::ClientContext list_ctx;
  list_ctx.AddMetadata("authorization", "Bearer tok-b");
  v1::ListSessionsResponse list;
  ASSERT_TRUE(stub->ListSessions(&list_ctx, {}, &list).ok());
  EXPECT_EQ(list.sessions_size(), 0);
}

TEST(FerretdTlsTest, ServesOnlyOverTls) {
  const std::string dir = ::testing::TempDir() + "/ferretd-tls-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  // A self-signed certificate for 127.0.0.1, made at test time (scripts/install-deps.sh
  // installs openssl).
  const std::string make =
      "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=ferretd "
      "-addext subjectAltName=IP:127.0.0.1 -keyout " +
      dir + "/key.pem -out " + dir + "/cert.pem >/dev/null 2>&1";
  ASSERT_EQ(std::system(make.c_str()), 0) << "openssl could not make a test certificate";
  FerretdProcess server({"--tls-cert", dir + "/cert.pem", "--tls-key", dir + "/key.pem"});
  ASSERT_TRUE(server.Start()) << server.log();
  EXPECT_NE(server.log().find("(TLS;"), std::string::npos) << server.log();

  client::ConnectionOptions tls;
  tls.server = server.address();
  tls.tls_ca = dir + "/cert.pem";
  auto channel = client::MakeChannel(tls);
  ASSERT_TRUE(channel.ok());
  auto health = grpc::health::v1::Health::NewStub(*channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status ok = health->Check(&ctx, {}, &response);
  ASSERT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING);

  auto plain = grpc::health::v1::Health::NewStub(server.Channel());  // no TLS
  grpc::ClientContext plain_ctx;
  plain_ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(3));
  EXPECT_FALSE(plain->Check(&plain_ctx, {}, &response).ok());
  std::filesystem::remove_all(dir);
}

// Mutual TLS: a client without a certificate of the configured CA is refused; one with it
// is served.
TEST(FerretdTlsTest, MutualTlsNeedsAClientCertificateOfTheCa) {
  const std::string dir = ::testing::TempDir() + "/ferret-mtls-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  auto run = [&](const std::string& command) {
    return std::system(fmt::format("cd {} && {} >/dev/null 2>&1", dir, command).c_str());
  };
  // A CA, and a server and a client certificate it signs.
  ASSERT_EQ(run("openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=ferret-test-ca "
                "-keyout ca-key.pem -out ca.pem"),
            0);
  for (const std::string who : {"server", "client"}) {
    const std::string san = who == "server" ? "subjectAltName=IP:127.0.0.1,DNS:localhost"
                                            : "extendedKeyUsage=clientAuth";
    ASSERT_EQ(run(fmt::format("openssl req -newkey rsa:2048 -nodes -subj /CN={0} -keyout "
                              "{0}-key.pem -out {0}.csr",
                              who)),
              0);
    ASSERT_EQ(run(fmt::format("printf '{1}' > {0}.ext && openssl x509 -req -in {0}.csr -CA "
                              "ca.pem -CAkey ca-key.pem -CAcreateserial -days 1 -extfile "
                              "{0}.ext -out {0}.pem",
                              who, san)),
              0);
  }
  FerretdProcess server({"--tls-cert", dir + "/server.pem", "--tls-key", dir + "/server-key.pem",
                         "--tls-client-ca", dir + "/ca.pem"});
  ASSERT_TRUE(server.Start()) << server.log();

  auto check = [&](const client::ConnectionOptions& options) {
    auto channel = client::MakeChannel(options);
    EXPECT_TRUE(channel.ok());
    if (!channel.ok()) return grpc::Status(grpc::StatusCode::INTERNAL, "no channel");
    auto health = grpc::health::v1::Health::NewStub(*channel);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    grpc::health::v1::HealthCheckResponse response;
    return health->Check(&ctx, {}, &response);
  };
  client::ConnectionOptions anonymous;
  anonymous.server = server.address();
  anonymous.tls_ca = dir + "/ca.pem";
  EXPECT_FALSE(check(anonymous).ok()) << "a client without a certificate was served";
  client::ConnectionOptions known = anonymous;
  known.tls_cert = dir + "/client.pem";
  known.tls_key = dir + "/client-key.pem";
  const grpc::Status served = check(known);
  EXPECT_TRUE(served.ok()) << served.error_message();
  // A self-signed client certificate, not one of the CA's, is refused too.
  ASSERT_EQ(run("openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=stranger "
                "-keyout stranger-key.pem -out stranger.pem"),
            0);
  client::ConnectionOptions stranger = anonymous;
  stranger.tls_cert = dir + "/stranger.pem";
  stranger.tls_key = dir + "/stranger-key.pem";
  EXPECT_FALSE(check(stranger).ok());
  std::filesystem::remove_all(dir);
}

// The semantic detector configured on the server (scripts/make-test-yolo.py's constant model,
// classes "cup" and "box"): sessions naming a class of it run it on their sensor frames;
// naming another class is refused; a model that is no YOLOv5 head keeps ferretd from starting.
TEST(FerretdSemanticTest, SessionsNamingAClassOfTheModelUseIt) {
  const char* data = std::getenv("FERRET_TEST_DATA");
  ASSERT_NE(data, nullptr);
  const std::string model = std::string(data) + "/constant_yolo.onnx";
  ASSERT_TRUE(std::filesystem::exists(model)) << model << " (scripts/fetch-test-data.sh)";
  const std::string classes = ::testing::TempDir() + "/ferret-classes.txt";
  std::ofstream(classes) << "cup\nbox\n";
  FerretdProcess server({"--semantic-model", model, "--semantic-classes", classes});
  ASSERT_TRUE(server.Start()) << server.log();
  EXPECT_NE(server.log().find("semantic detector"), std::string::npos) << server.log();

  const sim::Scene scene = LoadScene("hidden_1");
  RemoteEpisodeOptions options = Deterministic(1, 300);
  options.sensor_frames = true;
  options.target_class = "mug";
  auto stub = server.Stub();
  auto refused = RemoteEpisode::Start(stub.get(), scene, options);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(refused.status().message()).find("target.class_name 'mug'"),
            std::string::npos)
      << refused.status();

  options.target_class = "cup";
  auto e = RemoteEpisode::Start(stub.get(), scene, options);
  ASSERT_TRUE(e.ok()) << e.status();
  for (int i = 0; i < 2; ++i) ASSERT_TRUE((*e)->Advance().ok());
  EXPECT_GT((*e)->last_reply().stats().perception_seconds(), 0.0);
  EXPECT_GE((*e)->last_reply().belief().objects(), 1u);

  std::string out;
  const std::string relu = std::string(data) + "/extracted";
  std::string relu_model;
  for (const auto& f : std::filesystem::recursive_directory_iterator(relu)) {
    if (f.path().string().ends_with("node/test_relu/model.onnx")) relu_model = f.path().string();
  }
  ASSERT_FALSE(relu_model.empty());
  EXPECT_EQ(FerretdProcess::RunToExit(
                {"--listen", "127.0.0.1:0", "--store", ::testing::TempDir() + "/semantic-bad.db",
                 "--semantic-model", relu_model, "--semantic-classes", classes},
                &out),
            2);
  EXPECT_NE(out.find("semantic model"), std::string::npos) << out;
}

TEST(FerretdCommandLineTest, ClearErrorsAndExitCodes) {
  std::string out;
  EXPECT_EQ(FerretdProcess::RunToExit({"--listen", "0.0.0.0:0", "--store", "/tmp/x.db"}, &out), 2);
  EXPECT_NE(out.find("not loopback"), std::string::npos) << out;
  EXPECT_EQ(FerretdProcess::RunToExit(
                {"--listen", "127.0.0.1:0", "--store", "/nonexistent-dir/ferret.db"}, &out),
            1);
  EXPECT_NE(out.find("cannot open store"), std::string::npos) << out;
  const std::string config = ::testing::TempDir() + "/ferretd-bad.yaml";
  std::ofstream(config) << "listen: 127.0.0.1:0\nworkerz: 3\n";
  EXPECT_EQ(FerretdProcess::RunToExit({"--config", config}, &out), 2);
  EXPECT_NE(out.find("unknown key 'workerz'"), std::string::npos) << out;
  EXPECT_EQ(
      FerretdProcess::RunToExit({"--listen", "127.0.0.1:0", "--perception-threads", "-1"}, &out),
      2);
  EXPECT_NE(out.find("perception_threads = -1"), std::string::npos) << out;
  EXPECT_EQ(FerretdProcess::RunToExit({"--listen", "127.0.0.1:0", "--planning-nice", "20"}, &out),
            2);
  EXPECT_NE(out.find("planning_nice = 20, must be in [0, 19]"), std::string::npos) << out;

  FerretdProcess first;
  ASSERT_TRUE(first.Start());
  EXPECT_EQ(FerretdProcess::RunToExit(
                {"--listen", first.address(), "--store", first.dir() + "/other.db"}, &out),
            1);
  EXPECT_NE(out.find("cannot listen"), std::string::npos) << out;
}

}  // namespace
}  // namespace ferret::testing
