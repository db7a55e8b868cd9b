#include "client/convert/proto_json.h"

#include <fmt/format.h>
#include <google/protobuf/util/json_util.h>

namespace ferret::client {

std::string ProtoToJson(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

absl::Status ProtoFromJson(std::string_view json, std::string_view what,
                           google::protobuf::Message* out) {
  const auto s = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), out);
  if (!s.ok()) {
    return absl::InvalidArgumentError(fmt::format("{}: {}", what, std::string(s.message())));
  }
  return absl::OkStatus();
}

}  // namespace ferret::client
