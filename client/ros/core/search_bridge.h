// SearchBridge: the ferret side of a robot middleware node. It holds one search at a time: a
// session created from a scene file's workspace and robot plus the goal's target, steps it
// with captured frames over the Connect stream (RobotSession: reconnects and resends), and
// reads the belief to draw.
//
//   auto bridge = SearchBridge::Create(options);       // connects, loads the workspace
//   (*bridge)->Start(goal);                              // a new session
//   auto step = (*bridge)->Step(capture);                // -> the planned action
//   ... until step->done; (*bridge)->Close();
//
// The header compiles as C++17 (the ROS 1 adapter includes it); the implementation is C++20.
// Statuses carry the server's codes (INVALID_ARGUMENT for a refused frame, UNAVAILABLE when
// the server cannot be reached after the reconnects). Thread-safety: one call at a time.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/ros/core/bridge_types.h"

namespace ferret::client::ros_bridge {

struct SearchBridgeOptions {
  std::string server = "127.0.0.1:50051";  // ferretd's HOST:PORT
  std::string token;                       // bearer token ("" for none)
  std::string tls_ca;                      // PEM of the server's CA; "" for plaintext
  // A scene YAML (the format of scenes/): its workspace, robot and target size make the
  // session's; objects in it, if any, are not used.
  std::string scene_file;
  std::string planner;  // a planner's name as ferret-sim takes it; "" for the server's default
  double budget_seconds = 0;             // per step; 0 and no simulations: the server's 1 s
  std::uint64_t budget_simulations = 0;  // a fixed simulation count instead (reproducible)
  std::uint64_t seed = 0;                // the session's; 0: the server draws one
  std::map<std::string, std::string> labels;
  double step_timeout_seconds = 0;  // 0: the budget plus 30 s
  int max_reconnects = 16;          // per step (RobotSessionOptions)

  // INVALID_ARGUMENT naming the option: no server or scene, an unknown planner, a negative
  // budget or timeout.
  absl::Status Validate() const;
};

struct SearchGoal {
  std::vector<std::string> target_images;  // encoded PNG or JPEG, as the server takes them
  std::string target_class;                // "" for none
};

class SearchBridge {
 public:
  static absl::StatusOr<std::unique_ptr<SearchBridge>> Create(const SearchBridgeOptions& options);
  ~SearchBridge();
  SearchBridge(const SearchBridge&) = delete;
  SearchBridge& operator=(const SearchBridge&) = delete;

  // Closes the current search, if any, and creates a session for `goal`.
  absl::Status Start(const SearchGoal& goal);
  // One step with `capture`; FAILED_PRECONDITION without a started search.
  absl::StatusOr<PlannedStep> Step(const SensorCapture& capture);
  // The current session's belief (GetBelief), guess cells with P >= min_probability.
  absl::StatusOr<BeliefView> Belief(double min_probability);
  // Closes the current session (CloseSession); OK when there is none.
  absl::Status Close();

  std::string session_id() const;  // "" before Start and after Close
  std::uint32_t steps() const;     // steps of the current search
  // The head and lift of the workspace's initial configuration (for a robot that reports no
  // joint states: the bridge then reports what it last commanded, starting here).
  Joints initial_joints() const;

 private:
  struct Impl;
  explicit SearchBridge(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferret::client::ros_bridge
