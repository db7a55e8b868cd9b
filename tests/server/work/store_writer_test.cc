#include "server/work/store_writer.h"

#include <atomic>
#include <chrono>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

TEST(StoreWriterTest, WritesRunInTheOrderPostedAndReportTheirStatus) {
  StoreWriter writer;
  std::mutex mu;
  std::vector<int> order;
  std::vector<std::future<absl::Status>> done;
  done.reserve(20);
  for (int i = 0; i < 20; ++i) {
    done.push_back(writer.Post([&, i] {
      std::lock_guard lock(mu);
      order.push_back(i);
      return i == 7 ? absl::UnavailableError("disk full") : absl::OkStatus();
    }));
  }
  for (int i = 0; i < 20; ++i) {
    const absl::Status s = done[static_cast<std::size_t>(i)].get();
    EXPECT_EQ(s.ok(), i != 7) << i;
  }
  std::lock_guard lock(mu);
  ASSERT_EQ(order.size(), 20u);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(order[static_cast<std::size_t>(i)], i);
  EXPECT_EQ(writer.pending(), 0u);
}

TEST(StoreWriterTest, ADelayedWriteWaitsAndFlushRunsItAtOnce) {
  StoreWriter writer(std::chrono::milliseconds(5000));
  std::atomic<bool> ran{false};
  const auto posted = std::chrono::steady_clock::now();
  std::future<absl::Status> done = writer.Post([&] {
    ran = true;
    return absl::OkStatus();
  });
  EXPECT_EQ(done.wait_for(std::chrono::milliseconds(50)), std::future_status::timeout);
  EXPECT_FALSE(ran);
  EXPECT_EQ(writer.pending(), 1u);
  writer.Flush();  // shutdown: nothing queued is left behind, nor waits for its delay
  EXPECT_TRUE(ran);
  EXPECT_TRUE(done.get().ok());
  EXPECT_LT(std::chrono::steady_clock::now() - posted, std::chrono::seconds(4));
  // After Flush, a write runs on the caller's thread.
  const std::thread::id caller = std::this_thread::get_id();
  std::thread::id ran_on;
  EXPECT_TRUE(writer
                  .Post([&] {
                    ran_on = std::this_thread::get_id();
                    return absl::OkStatus();
                  })
                  .get()
                  .ok());
  EXPECT_EQ(ran_on, caller);
}

}  // namespace
}  // namespace ferret::server
