#include "server/session/event_feed.h"

#include <chrono>
#include <vector>

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

v1::SessionEvent StepEvent(std::uint64_t sequence) {
  v1::SessionEvent e;
  e.set_kind(v1::SessionEvent::KIND_STEP);
  e.mutable_step()->set_sequence(sequence);
  return e;
}

TEST(EventFeedTest, KeepLastDropsTheOlderEventsAndNumberingGoesOn) {
  EventFeed feed;
  for (std::uint64_t i = 1; i <= 20; ++i) feed.Publish(StepEvent(i));
  feed.KeepLast(8);
  std::vector<v1::SessionEvent> out;
  EXPECT_EQ(feed.Wait(0, std::chrono::milliseconds(0), &out), 20u);
  ASSERT_EQ(out.size(), 8u);
  EXPECT_EQ(out.front().step().sequence(), 13u);
  EXPECT_EQ(out.back().step().sequence(), 20u);

  // A watcher that had read up to event 17 gets the three after it.
  out.clear();
  feed.Wait(17, std::chrono::milliseconds(0), &out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out.front().step().sequence(), 18u);

  feed.Publish(StepEvent(21));
  out.clear();
  EXPECT_EQ(feed.Wait(20, std::chrono::milliseconds(0), &out), 21u);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out.front().step().sequence(), 21u);
}

}  // namespace
}  // namespace ferret::server
