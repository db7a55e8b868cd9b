#include "server/work/checkpointer.h"

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <thread>

#include <sys/resource.h>
#include <unistd.h>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

// Stores when due; gives way the first `yields` times it may.
class FakeSession final : public Checkpointable {
 public:
  explicit FakeSession(int yields = 0) : yields_(yields) {}
  absl::StatusOr<bool> Checkpoint(bool may_yield, StoreWriter* writes) override {
    ++calls;
    taken_at_nice = ThreadNice();
    if (broken) return absl::UnavailableError("disk full");
    if (may_yield && yields_ > 0) {
      --yields_;
      return absl::AbortedError("a step arrived");
    }
    if (!due.exchange(false)) return false;
    const auto store = [this] {
      written_at_nice = ThreadNice();
      ++stored;
      return absl::OkStatus();
    };
    if (absl::Status s = writes != nullptr ? writes->Post(store).get() : store(); !s.ok()) return s;
    return true;
  }
  static int ThreadNice() { return getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid())); }
  std::atomic<int> taken_at_nice{-100};
  std::atomic<int> written_at_nice{-100};
  std::atomic<int> calls{0};
  std::atomic<int> stored{0};
  std::atomic<bool> due{true};
  std::atomic<bool> broken{false};

 private:
  int yields_;
};

bool WaitFor(const std::function<bool()>& done) {
  for (int i = 0; i < 500 && !done(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  return done();
}

TEST(CheckpointerTest, ScheduledSessionsAreCheckpointedInTheBackground) {
  LatencyRecorder metrics;
  Checkpointer checkpointer(&metrics);
  auto a = std::make_shared<FakeSession>();
  auto b = std::make_shared<FakeSession>();
  checkpointer.Schedule(a);
  checkpointer.Schedule(b);
  EXPECT_TRUE(WaitFor([&] { return a->stored == 1 && b->stored == 1; }));
  EXPECT_TRUE(WaitFor([&] { return metrics.Summary("checkpoint").count == 2; }));
  EXPECT_EQ(metrics.Summary("checkpoint").errors, 0u);
}

// A write below normal priority would hold the store's one writer, which step commits wait
// for, while planning threads keep it off the core.
TEST(CheckpointerTest, SnapshotsAreTakenBelowNormalPriorityAndWrittenAtIt) {
  const int normal = FakeSession::ThreadNice();
  Checkpointer checkpointer;
  auto a = std::make_shared<FakeSession>();
  checkpointer.Schedule(a);
  ASSERT_TRUE(WaitFor([&] { return a->stored == 1; }));
  EXPECT_GT(a->taken_at_nice.load(), normal);
  EXPECT_EQ(a->written_at_nice.load(), normal);
}

TEST(CheckpointerTest, TheStoresHousekeepingRunsAfterEachAttemptOnTheBackgroundThread) {
  // The store's WAL is copied into its database file there, not inside a step's commit.
  std::atomic<int> maintained{0};
  std::atomic<bool> on_caller{false};
  const std::thread::id caller = std::this_thread::get_id();
  Checkpointer checkpointer(nullptr, [&] {
    if (std::this_thread::get_id() == caller) on_caller = true;
    ++maintained;
  });
  auto stored = std::make_shared<FakeSession>();
  auto busy = std::make_shared<FakeSession>(/*yields=*/1);
  checkpointer.Schedule(stored);
  EXPECT_TRUE(WaitFor([&] { return maintained == 1; }));
  EXPECT_EQ(stored->stored, 1);
  checkpointer.Schedule(busy);  // gives way: still an attempt
  EXPECT_TRUE(WaitFor([&] { return maintained == 2; }));
  EXPECT_EQ(busy->stored, 0);
  checkpointer.Flush();
  busy->due = true;
  checkpointer.Schedule(busy);  // runs on this thread, which may be a step's
  EXPECT_EQ(busy->stored, 1);
  EXPECT_EQ(maintained, 2);
  EXPECT_FALSE(on_caller);
}

TEST(CheckpointerTest, AFailedCheckpointIsAnErrorAndADeferredOneIsNot) {
  LatencyRecorder metrics;
  Checkpointer checkpointer(&metrics);
  auto broken = std::make_shared<FakeSession>();
  broken->broken = true;
  auto busy = std::make_shared<FakeSession>(/*yields=*/1);
  checkpointer.Schedule(broken);
  checkpointer.Schedule(busy);
  EXPECT_TRUE(WaitFor([&] { return metrics.Summary("checkpoint_deferred").count == 1; }));
  EXPECT_EQ(metrics.Summary("checkpoint").count, 1u);
  EXPECT_EQ(metrics.Summary("checkpoint").errors, 1u);
  EXPECT_EQ(metrics.Summary("checkpoint_deferred").errors, 0u);
}

TEST(CheckpointerTest, AYieldedCheckpointWaitsForTheNextScheduleAndFlushFinishesIt) {
  LatencyRecorder metrics;
  Checkpointer checkpointer(&metrics);
  auto busy = std::make_shared<FakeSession>(/*yields=*/100);
  checkpointer.Schedule(busy);
  EXPECT_TRUE(WaitFor([&] { return busy->calls == 1; }));
  EXPECT_EQ(busy->stored, 0);
  EXPECT_TRUE(WaitFor([&] { return metrics.Summary("checkpoint_deferred").count == 1; }));
  EXPECT_EQ(metrics.Summary("checkpoint_deferred").errors, 0u);
  EXPECT_EQ(metrics.Summary("checkpoint").count, 0u);
  // Shutdown: what is queued runs to the end without yielding.
  checkpointer.Schedule(busy);
  checkpointer.Flush();
  EXPECT_EQ(busy->stored, 1);
  // After Flush, scheduling runs at once on the caller's thread.
  busy->due = true;
  checkpointer.Schedule(busy);
  EXPECT_EQ(busy->stored, 2);
}

}  // namespace
}  // namespace ferret::server
