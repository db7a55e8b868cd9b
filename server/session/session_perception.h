// A session's perception pipeline, made from its config and what the server's configuration
// gives every session.
#pragma once

#include <memory>

#include "absl/status/statusor.h"
#include "ferret/v1/session.pb.h"
#include "perception/pipeline.h"
#include "server/convert/session_config_convert.h"

namespace ferret::server {

// What every session's perception takes from the server's configuration.
struct PerceptionSetup {
  // The semantic detector, used by sessions whose target names one of its classes.
  perception::YoloOptions semantic;  // model_path empty: none
};

// The pipeline of a session with `config` (`domain` its conversion): the target images are the
// detector's templates. INVALID_ARGUMENT for an image that does not decode or has no texture to
// match, or a target class the semantic model does not have.
absl::StatusOr<std::unique_ptr<perception::Pipeline>> MakePerception(
    const v1::SessionConfig& config, const DomainConfig& domain, const PerceptionSetup& setup);

}  // namespace ferret::server
