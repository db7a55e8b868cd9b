#include "server/session/redo_record.h"

#include <cstring>

#include "server/session/observation_packing.h"

namespace ferret::server {
namespace {

constexpr std::string_view kTag = "FRD2";
constexpr std::string_view kFirstTag = "FRD1";

template <typename T>
void Put(std::string& out, T v) {
  char bytes[sizeof(v)];
  std::memcpy(bytes, &v, sizeof(v));
  out.append(bytes, sizeof(v));
}

template <typename T>
bool Take(std::string_view& in, T* v) {
  if (in.size() < sizeof(*v)) return false;
  std::memcpy(v, in.data(), sizeof(*v));
  in.remove_prefix(sizeof(*v));
  return true;
}

bool TakeBytes(std::string_view& in, std::string_view* bytes) {
  std::uint64_t n = 0;
  if (!Take(in, &n) || n > in.size()) return false;
  *bytes = in.substr(0, n);
  in.remove_prefix(n);
  return true;
}

std::string Encode(const RedoRecord& record, std::string_view packed_observation) {
  const std::string action = record.override_action.kind_case() == v1::Action::KIND_NOT_SET
                                 ? std::string()
                                 : record.override_action.SerializeAsString();
  std::string out(kTag);
  Put(out, record.simulations);
  Put(out, record.removed_object);
  Put(out, record.perception_seconds);
  Put<std::uint64_t>(out, packed_observation.size());
  out += packed_observation;
  Put<std::uint64_t>(out, action.size());
  out += action;
  return out;
}

}  // namespace

std::string EncodeRedo(const RedoRecord& record) {
  return Encode(record, PackObservation(record.observation));
}

std::string EncodeRedoWithoutObservation(const RedoRecord& record) { return Encode(record, {}); }

absl::StatusOr<RedoRecord> DecodeRedo(std::string_view bytes, std::string_view frame) {
  const absl::Status damaged = absl::DataLossError("not a redo record, or a damaged one");
  const std::string_view tag = bytes.substr(0, kTag.size());
  if (tag != kTag && tag != kFirstTag) return damaged;
  const bool first = tag == kFirstTag;
  bytes.remove_prefix(kTag.size());
  RedoRecord r;
  std::string_view observation, action;
  if (!Take(bytes, &r.simulations)) return damaged;
  if (!first && (!Take(bytes, &r.removed_object) || !Take(bytes, &r.perception_seconds))) {
    return damaged;
  }
  if (!TakeBytes(bytes, &observation) || !TakeBytes(bytes, &action) || !bytes.empty()) {
    return damaged;
  }
  if (first) {
    if (!r.observation.ParseFromArray(observation.data(), static_cast<int>(observation.size()))) {
      return damaged;
    }
  } else {
    if (observation.empty()) observation = frame;
    if (observation.empty()) {
      return absl::DataLossError("a redo record whose frame is stored apart, without that frame");
    }
    auto unpacked = UnpackObservation(observation);
    if (!unpacked.ok()) return damaged;
    r.observation = *std::move(unpacked);
  }
  if (!r.override_action.ParseFromArray(action.data(), static_cast<int>(action.size()))) {
    return damaged;
  }
  return r;
}

}  // namespace ferret::server
