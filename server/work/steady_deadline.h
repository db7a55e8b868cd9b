// A steady-clock time point as the absl::Time that absl::Mutex waits take (absl waits on the
// system clock; the distance from now is what carries over).
#pragma once

#include <chrono>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace ferret::server {

inline absl::Time AbslDeadline(std::chrono::steady_clock::time_point t) {
  return absl::Now() + absl::FromChrono(t - std::chrono::steady_clock::now());
}

}  // namespace ferret::server
