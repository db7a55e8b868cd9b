// StepCounters: totals over the server's life of what its steps did (planned steps,
// simulations run fresh and replayed, steps answered again from the stored reply), for the
// Prometheus endpoint; rates and shares are the scraper's to compute. Thread-safe (relaxed
// atomics: each total is exact, a scrape may see one step's counts half added).
#pragma once

#include <atomic>
#include <cstdint>

namespace ferret::server {

struct StepCounters {
  std::atomic<std::uint64_t> steps{0};           // steps planned (replayed answers excluded)
  std::atomic<std::uint64_t> replayed_steps{0};  // resent steps answered from the stored reply
  std::atomic<std::uint64_t> simulations_fresh{0};
  std::atomic<std::uint64_t> simulations_replayed{0};  // GPOMCP's replayed histories

  void Add(std::atomic<std::uint64_t>& total, std::uint64_t n) {
    total.fetch_add(n, std::memory_order_relaxed);
  }
  static std::uint64_t Read(const std::atomic<std::uint64_t>& total) {
    return total.load(std::memory_order_relaxed);
  }
};

}  // namespace ferret::server
