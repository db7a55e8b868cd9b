// StoreLock: one ferretd per store. Two servers on one SQLite file would both restore its
// sessions and both answer the same sequence numbers; the second must refuse to start. The lock
// is an flock(2) on `<store>.lock`, which holds the owner's pid for the message; the kernel
// releases it when the owner exits, however it exits (kill -9 included), so a restarted server
// never finds a stale lock.
//
// Thread-safety: an owned file descriptor, nothing shared.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace ferret::server {

class StoreLock {
 public:
  // FAILED_PRECONDITION naming the other process (its pid when it wrote one) when another
  // holds the lock; UNAVAILABLE when the lock file cannot be opened.
  static absl::StatusOr<StoreLock> Acquire(const std::string& store_path);

  StoreLock(StoreLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  StoreLock& operator=(StoreLock&& other) noexcept;
  StoreLock(const StoreLock&) = delete;
  StoreLock& operator=(const StoreLock&) = delete;
  ~StoreLock();  // releases the lock

 private:
  explicit StoreLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace ferret::server
