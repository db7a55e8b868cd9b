// The bad-input matrix: every numeric field of CreateSession, Step and OverrideNextAction
// (found by reflection over the messages, so that a field added to the API is covered without
// touching this file) set to NaN, +-inf, -1, 0, 1e12 and 2^31, sent to a real ferretd. Shared by
// the hardening test, which asserts on one pass, and ferret-misbehave, which repeats it beside a
// load benchmark.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "ferret/v1/service.grpc.pb.h"
#include "sim/scene.h"

namespace ferret::testing {

struct MatrixResult {
  int rows = 0;
  std::size_t create_fields = 0, step_fields = 0, override_fields = 0;
  // Rows answered with a code they must not get (a non-finite number accepted, or UNKNOWN,
  // INTERNAL, UNAVAILABLE: a crash or a broken invariant), one line each.
  std::vector<std::string> failures;
};

// One pass over the matrix on sessions of `scene`; every session it creates is closed again.
MatrixResult RunBadInputMatrix(v1::Ferret::Stub& stub, const sim::Scene& scene);

// CloseSession with a 20 s deadline; its code.
grpc::StatusCode CloseSession(v1::Ferret::Stub& stub, const std::string& id);

}  // namespace ferret::testing
