// HeldSessions: the sessions one replica holds on a shared PostgreSQL store
// (postgres_session_store.h), each at its epoch, and a thread that calls `renew` every third
// of a lease. Renewal is for the sessions used (looked up or written) within a lease: a
// session whose robot is routed to another replica (the proxy's hash moved) is no longer
// renewed, so that replica takes it over once the lease ends. Holding survives an expired
// lease: the session is this replica's until another takes it (its writes check the epoch).
//
// Thread-safety: all methods may be called from several threads at once.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace ferret::server {

class HeldSessions {
 public:
  using Clock = std::chrono::steady_clock;

  HeldSessions(double lease_seconds, std::function<void()> renew)
      : lease_(absl::Seconds(lease_seconds)),
        renew_(std::move(renew)),
        thread_([this] { Run(); }) {}
  ~HeldSessions() {
    {
      absl::MutexLock lock(&mu_);
      stop_ = true;
    }
    thread_.join();
  }
  HeldSessions(const HeldSessions&) = delete;
  HeldSessions& operator=(const HeldSessions&) = delete;

  void Hold(const std::string& id, std::int64_t epoch) {
    absl::MutexLock lock(&mu_);
    held_[id] = {epoch, Clock::now()};
  }
  // The epoch `id` is held at (and the session counts as used now).
  std::optional<std::int64_t> Use(const std::string& id) {
    absl::MutexLock lock(&mu_);
    auto it = held_.find(id);
    if (it == held_.end()) return std::nullopt;
    it->second.used = Clock::now();
    return it->second.epoch;
  }
  // Forgets `id` when it is still held at `epoch` (a newer take-over by this replica stays).
  void Drop(const std::string& id, std::optional<std::int64_t> epoch = std::nullopt) {
    absl::MutexLock lock(&mu_);
    auto it = held_.find(id);
    if (it != held_.end() && (!epoch || it->second.epoch == *epoch)) held_.erase(it);
  }
  // Every held session with its epoch; `in_use`: those used within a lease.
  std::map<std::string, std::int64_t> Held(std::vector<std::string>* in_use) const {
    absl::MutexLock lock(&mu_);
    const Clock::time_point since = Clock::now() - absl::ToChronoNanoseconds(lease_);
    std::map<std::string, std::int64_t> out;
    for (const auto& [id, h] : held_) {
      out.emplace(id, h.epoch);
      if (h.used >= since) in_use->push_back(id);
    }
    return out;
  }

 private:
  struct Entry {
    std::int64_t epoch = 0;
    Clock::time_point used;
  };

  void Run() {
    for (;;) {
      {
        absl::MutexLock lock(&mu_);
        mu_.AwaitWithTimeout(absl::Condition(&stop_), lease_ / 3);
        if (stop_) return;
      }
      renew_();
    }
  }

  const absl::Duration lease_;
  const std::function<void()> renew_;
  mutable absl::Mutex mu_;
  std::map<std::string, Entry> held_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;  // last: starts once the rest is built
};

}  // namespace ferret::server
