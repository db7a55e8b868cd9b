// CommitLead: how long before a step's deadline its redo record is posted to the store, so
// that the write has finished when the search does (the commitment, server_session.h). It
// follows the store: the lead is the larger of a floor and the 95th percentile of the last
// `window` redo records' times from post to stored, plus a margin; and at most `max_share`
// of the step's planning time, since a count fixed earlier is a worse prediction of what the
// search would have run (searches slow down as their trees grow). A disk that turns slow
// thus moves the write earlier instead of making replies wait for it.
//
// Thread-safety: all methods may be called concurrently.
#pragma once

#include <atomic>
#include <cstddef>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {

struct CommitLeadOptions {
  double floor_seconds = 0.005;  // the lead with a fast store (ServerOptions::commit_lead_seconds)
  double margin_seconds = 0.001;
  double quantile = 0.95;
  double max_share = 0.25;  // of the step's planning time
  std::size_t window = 128;

  // floor > 0 and finite, margin >= 0, quantile in (0, 1], max_share in (0, 1), window >= 1.
  absl::Status Validate() const;
};

class CommitLead {
 public:
  // Precondition: options.Validate() is OK.
  explicit CommitLead(const CommitLeadOptions& options = {});

  // The lead for a step that may plan `planning_seconds` (infinite: no cap but the floor's).
  double Seconds(double planning_seconds) const;
  // One redo record's time from being posted to being stored.
  void Record(double post_to_stored_seconds);

 private:
  CommitLeadOptions options_;
  absl::Mutex mu_;
  std::vector<double> ring_ ABSL_GUARDED_BY(mu_);
  std::size_t next_ ABSL_GUARDED_BY(mu_) = 0;
  std::atomic<double> wanted_;  // max(floor, quantile + margin) over the ring
};

}  // namespace ferret::server
