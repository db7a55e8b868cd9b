// A recorded episode on disk: what a robot sent, frame by frame, so that perception and the
// planner can be run again on it through a real ferretd (`ferret-sim --replay DIR`), whether
// the frames came from the simulator (`ferret-sim --record DIR`) or from a real sensor.
//
// The format ("ferret-recording-1"), one directory:
//
//   recording.json      the index: {"format": "ferret-recording-1",
//                         "session_config": SessionConfig in protobuf JSON, without the
//                           target's images,
//                         "target_images": ["target_0.png", ...],
//                         "frames": [{"cloud": "frame_0001.pcd", "image": "frame_0001.png",
//                           "intrinsics": CameraIntrinsics, "camera_pose": Pose (the camera's
//                           optical frame in the robot's base frame), "robot": RobotState,
//                           "stamp": seconds, "answered": Action (what the recording run's
//                           server answered to this frame, which the robot then executed;
//                           optional)}, ...]}
//   frame_NNNN.pcd      the frame's cloud in the camera's optical frame, metres (binary PCD;
//                       organized when the sensor's was; any PCD PCL reads will do)
//   frame_NNNN.png      its colour image (optional: "image" absent or "")
//   target_K.png        the target's reference images
//
// Field names in the JSON are the protos' (snake_case); a hand-written index may leave out
// what it does not have (intrinsics: the robot model's camera; robot: zeros). The clouds may be
// anything a sensor frame takes (README "Perception": unorganized, millimetres, no colour).
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ferret/v1/observation.pb.h"
#include "ferret/v1/session.pb.h"

namespace ferret::client {

inline constexpr char kRecordingFormat[] = "ferret-recording-1";

struct Recording {
  v1::SessionConfig config;             // with the target's images
  std::vector<v1::Observation> frames;  // each with robot state and a sensor frame
  std::vector<v1::Action> answered;     // per frame; kind unset where the index has none
};

// Writes frames as they come; the index is rewritten after each, so a recording cut short is
// still a valid one of the frames written.
class RecordingWriter {
 public:
  // Creates `dir` (it may exist; a previous recording in it is replaced) and writes the config's
  // target images. INVALID_ARGUMENT when the directory cannot be written.
  static absl::StatusOr<RecordingWriter> Create(const std::string& dir,
                                                const v1::SessionConfig& config);
  // `observation` must carry a sensor frame (INVALID_ARGUMENT otherwise); `answered` is the
  // server's answer to it (kind unset: none recorded).
  absl::Status Add(const v1::Observation& observation, const v1::Action& answered = {});
  int frames() const { return static_cast<int>(frames_.size()); }

 private:
  absl::Status WriteIndex() const;

  std::string dir_;
  std::string config_json_;
  std::vector<std::string> target_images_;
  std::vector<std::string> frames_;  // each frame's index entry, JSON
};

// Reads a recording: NOT_FOUND without recording.json, INVALID_ARGUMENT naming the file or the
// field that is wrong.
absl::StatusOr<Recording> LoadRecording(const std::string& dir);

}  // namespace ferret::client
