// Protobuf messages as JSON and back, as the client tools write them to files and pipes
// (recording.json, ferret-world's lines): the canonical JSON form with the protos' field names
// (snake_case), bytes as base64.
#pragma once

#include <string>
#include <string_view>

#include <google/protobuf/message.h>
#include "absl/status/status.h"

namespace ferret::client {

std::string ProtoToJson(const google::protobuf::Message& message);
// INVALID_ARGUMENT naming `what` and the parser's reason.
absl::Status ProtoFromJson(std::string_view json, std::string_view what,
                           google::protobuf::Message* out);

}  // namespace ferret::client
