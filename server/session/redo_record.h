// RedoRecord: what re-executing a completed step exactly needs, stored with the step when its
// snapshot is deferred. The domain session is deterministic for a given measurement and
// simulation count (search_session.h, Restore), and perception for a given frame and state
// (perception/pipeline.h), so the observation as received (a sensor frame or measurements),
// the object whose track perception retired first, the number of simulations the planner ran
// and the operator's override that was applied reproduce the step: the same perception state,
// belief, tree and action.
//
// Stored form: "FRD2", then u64 simulations, u64 removed object, f64 perception seconds, u64
// length + the observation packed (observation_packing.h; empty when it is stored apart, as
// the step's frame: SessionStore::SaveFrame), u64 length + serialized ferret.v1.Action (empty
// when no override was applied), little-endian. "FRD1" records (u64
// simulations, u64 length + serialized ferret.v1.Observation, u64 length + action) still decode.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "ferret/v1/action.pb.h"
#include "ferret/v1/observation.pb.h"

namespace ferret::server {

struct RedoRecord {
  std::uint64_t simulations = 0;
  v1::Observation observation;
  v1::Action override_action;  // kind not set: none applied
  // Sensor steps: the session object the robot reported taken away since the step before (0:
  // none), whose track perception ended before the frame; and perception's time, which a
  // restore spends again.
  std::uint64_t removed_object = 0;
  double perception_seconds = 0.0;
};

std::string EncodeRedo(const RedoRecord& record);
// The same without the observation, which is stored apart (PackObservation of it, as the
// step's frame); `record.observation` is not read.
std::string EncodeRedoWithoutObservation(const RedoRecord& record);
// `frame`: the step's frame stored apart, for a record written without its observation.
// DATA_LOSS for bytes that are not a redo record, or a record without its observation and no
// frame.
absl::StatusOr<RedoRecord> DecodeRedo(std::string_view bytes, std::string_view frame = {});

}  // namespace ferret::server
