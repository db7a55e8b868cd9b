#include "server/work/planning_pool.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

#include <sys/resource.h>
#include <unistd.h>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

using std::chrono::milliseconds;

// Waits (bounded) until `pool` has `n` jobs queued.
void WaitQueued(const PlanningPool& pool, int n) {
  for (int i = 0; i < 5000 && pool.queued() < n; ++i) std::this_thread::sleep_for(milliseconds(1));
  ASSERT_EQ(pool.queued(), n);
}

// Occupies one slot of `pool` from another thread until `release` is set.
std::thread HoldSlot(PlanningPool& pool, std::atomic<bool>& holding, std::atomic<bool>& release) {
  std::thread t([&] {
    ASSERT_TRUE(pool.Run(
                        [&] {
                          holding = true;
                          while (!release) std::this_thread::sleep_for(milliseconds(1));
                        },
                        nullptr, nullptr, nullptr)
                    .ok());
  });
  while (!holding) std::this_thread::sleep_for(milliseconds(1));
  return t;
}

TEST(PlanningPoolTest, AJobWithAFreeSlotRunsOnTheCallersThreadWithoutWaiting) {
  PlanningPool pool(1, 4);
  std::thread::id ran_on;
  double queue_seconds = -1.0;
  ASSERT_TRUE(
      pool.Run([&] { ran_on = std::this_thread::get_id(); }, nullptr, nullptr, &queue_seconds)
          .ok());
  EXPECT_EQ(ran_on, std::this_thread::get_id());
  EXPECT_EQ(queue_seconds, 0.0);
  EXPECT_EQ(pool.in_flight(), 0);
}

int ThreadNice() { return getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid())); }

// Niced workers leave the cores to the threads that answer robots; the caller's thread keeps
// its priority (it could not take it back).
TEST(PlanningPoolTest, WithNicedWorkersEveryJobPlansOnAWorkerBelowTheCaller) {
  PlanningPool pool(1, 4, 5);
  const int caller_nice = ThreadNice();
  for (int i = 0; i < 3; ++i) {
    std::thread::id ran_on;
    int job_nice = -100;
    double queue_seconds = -1.0;
    ASSERT_TRUE(pool.Run(
                        [&] {
                          ran_on = std::this_thread::get_id();
                          job_nice = ThreadNice();
                        },
                        nullptr, nullptr, &queue_seconds)
                    .ok());
    EXPECT_NE(ran_on, std::this_thread::get_id());
    EXPECT_EQ(job_nice, std::min(caller_nice + 5, 19));
    EXPECT_GE(queue_seconds, 0.0);
  }
  EXPECT_EQ(ThreadNice(), caller_nice);
  EXPECT_EQ(pool.in_flight(), 0);
}

TEST(PlanningPoolTest, NoMoreJobsRunAtOnceThanSlots) {
  PlanningPool pool(2, 64);
  std::atomic<int> running{0};
  std::atomic<int> most{0};
  std::atomic<int> ran{0};
  std::vector<std::thread> callers;
  callers.reserve(8);
  for (int i = 0; i < 8; ++i) {
    callers.emplace_back([&] {
      ASSERT_TRUE(pool.Run(
                          [&] {
                            const int now = ++running;
                            int seen = most.load();
                            while (now > seen && !most.compare_exchange_weak(seen, now)) {
                            }
                            std::this_thread::sleep_for(milliseconds(5));
                            --running;
                            ++ran;
                          },
                          nullptr, nullptr, nullptr)
                      .ok());
    });
  }
  for (std::thread& t : callers) t.join();
  EXPECT_EQ(ran.load(), 8);
  EXPECT_LE(most.load(), 2);
  EXPECT_GE(most.load(), 1);
}

TEST(PlanningPoolTest, JobsThatFindTheSlotsTakenRunInArrivalOrderOnTheWorkers) {
  PlanningPool pool(1, 8);
  std::atomic<bool> holding{false}, release{false};
  std::thread holder = HoldSlot(pool, holding, release);
  std::mutex mu;
  std::vector<int> order;
  std::vector<std::thread::id> threads;
  std::vector<std::thread> callers;
  callers.reserve(3);
  std::vector<double> waits(3, -1.0);
  std::vector<std::thread::id> caller_ids(3);
  for (int i = 0; i < 3; ++i) {
    callers.emplace_back([&, i] {
      caller_ids[static_cast<std::size_t>(i)] = std::this_thread::get_id();
      ASSERT_TRUE(pool.Run(
                          [&, i] {
                            std::lock_guard lock(mu);
                            order.push_back(i);
                            threads.push_back(std::this_thread::get_id());
                          },
                          nullptr, nullptr, &waits[static_cast<std::size_t>(i)])
                      .ok());
    });
    WaitQueued(pool, i + 1);
  }
  release = true;
  holder.join();
  for (std::thread& t : callers) t.join();
  ASSERT_EQ(order, (std::vector<int>{0, 1, 2}));
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NE(threads[i], caller_ids[i]) << i;
    EXPECT_GT(waits[i], 0.0) << i;
  }
}

TEST(PlanningPoolTest, ARunningInlineJobIsToldWhenItsClientGoesAway) {
  PlanningPool pool(1, 4);
  std::atomic<bool> client_gone{false};
  std::atomic<bool> cancel{false};
  const std::function<bool()> cancelled = [&] { return client_gone.load(); };
  std::thread::id ran_on;
  bool saw_cancel = false;
  std::thread leaver([&] {
    std::this_thread::sleep_for(milliseconds(30));
    client_gone = true;
  });
  ASSERT_TRUE(pool.Run(
                      [&] {
                        ran_on = std::this_thread::get_id();
                        // Bounded: without the watch this would end after 10 s, not hang.
                        for (int i = 0; i < 10000 && !cancel; ++i) {
                          std::this_thread::sleep_for(milliseconds(1));
                        }
                        saw_cancel = cancel.load();
                      },
                      cancelled, &cancel, nullptr)
                  .ok());
  leaver.join();
  EXPECT_EQ(ran_on, std::this_thread::get_id());
  EXPECT_TRUE(saw_cancel);
}

TEST(PlanningPoolTest, AQueuedJobWhoseClientWentAwayIsDroppedAndTheNextOneRuns) {
  PlanningPool pool(1, 4);
  std::atomic<bool> holding{false}, release{false};
  std::thread holder = HoldSlot(pool, holding, release);
  std::atomic<bool> dropped_ran{false};
  std::atomic<bool> gone{false};
  std::promise<absl::Status> dropped;
  std::thread first([&] {
    dropped.set_value(
        pool.Run([&] { dropped_ran = true; }, [&] { return gone.load(); }, nullptr, nullptr));
  });
  WaitQueued(pool, 1);
  gone = true;
  const absl::Status status = dropped.get_future().get();
  first.join();
  EXPECT_EQ(status.code(), absl::StatusCode::kCancelled) << status;
  release = true;
  holder.join();
  bool next_ran = false;
  EXPECT_TRUE(pool.Run([&] { next_ran = true; }, nullptr, nullptr, nullptr).ok());
  EXPECT_TRUE(next_ran);
  EXPECT_FALSE(dropped_ran.load());
}

TEST(PlanningPoolTest, AFullQueueAndAShutDownPoolRefuseWithTheirReasons) {
  PlanningPool pool(1, 1);
  std::atomic<bool> holding{false}, release{false};
  std::thread holder = HoldSlot(pool, holding, release);
  std::thread waiter([&] { EXPECT_TRUE(pool.Run([] {}, nullptr, nullptr, nullptr).ok()); });
  WaitQueued(pool, 1);
  const absl::Status full = pool.Run([] {}, nullptr, nullptr, nullptr);
  EXPECT_EQ(full.code(), absl::StatusCode::kResourceExhausted) << full;
  EXPECT_NE(full.message().find("max_queued_steps = 1"), std::string::npos) << full;
  pool.Shutdown();
  const absl::Status down = pool.Run([] {}, nullptr, nullptr, nullptr);
  EXPECT_EQ(down.code(), absl::StatusCode::kUnavailable) << down;
  // What had begun or was queued still runs.
  release = true;
  holder.join();
  waiter.join();
}

}  // namespace
}  // namespace ferret::server
