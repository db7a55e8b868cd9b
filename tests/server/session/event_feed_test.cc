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

  // The kept events come first, in order, then the ones published since; a second KeepLast
  // keeps across both.
  out.clear();
  feed.Wait(0, std::chrono::milliseconds(0), &out);
  ASSERT_EQ(out.size(), 9u);
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i].step().sequence(), 13u + i);
  feed.KeepLast(2);
  out.clear();
  EXPECT_EQ(feed.Wait(0, std::chrono::milliseconds(0), &out), 21u);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out.front().step().sequence(), 20u);
  EXPECT_EQ(out.back().step().sequence(), 21u);
}

TEST(EventFeedTest, KeptEventsCountTowardsTheCap) {
  EventFeed feed;
  for (std::uint64_t i = 1; i <= 10; ++i) feed.Publish(StepEvent(i));
  feed.KeepLast(10);
  for (std::uint64_t i = 11; i <= EventFeed::kMaxEvents + 5; ++i) feed.Publish(StepEvent(i));
  std::vector<v1::SessionEvent> out;
  feed.Wait(0, std::chrono::milliseconds(0), &out);
  ASSERT_EQ(out.size(), EventFeed::kMaxEvents);
  EXPECT_EQ(out.front().step().sequence(), 6u);
  EXPECT_EQ(out.back().step().sequence(), EventFeed::kMaxEvents + 5);
}

}  // namespace
}  // namespace ferret::server
