#include "server/metrics/latency_recorder.h"

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

TEST(LatencyRecorderTest, HistogramsCountEachSampleInItsBucketWithTheSum) {
  LatencyRecorder r(4);
  r.Record("planning", 0.0003);  // first bucket (<= 0.5 ms)
  r.Record("planning", 0.001);   // a bound belongs to its own bucket
  r.Record("planning", 0.7);     // (0.5, 1]
  r.Record("planning", 120.0);   // above every bound: +Inf only
  r.Record("planning", 0.002, /*error=*/true);
  const LatencyHistogram h = r.Histograms().at("planning");
  EXPECT_EQ(h.count, 5u);
  EXPECT_EQ(h.errors, 1u);
  EXPECT_DOUBLE_EQ(h.sum, 0.0003 + 0.001 + 0.7 + 120.0 + 0.002);
  EXPECT_EQ(h.buckets[0], 1u);
  EXPECT_EQ(h.buckets[1], 1u);
  EXPECT_EQ(h.buckets[2], 1u);  // 0.002 in (0.001, 0.0025]
  EXPECT_EQ(h.buckets[10], 1u);
  EXPECT_EQ(h.buckets.back(), 1u);
  EXPECT_FALSE(h.rpc);
  // The percentiles keep the last `window` samples; the histogram all of them.
  EXPECT_EQ(r.Summary("planning").count, 5u);
  EXPECT_DOUBLE_EQ(r.Summary("planning").max, 120.0);
}

TEST(LatencyRecorderTest, CallsAreCountedByStatusCode) {
  LatencyRecorder r;
  r.RecordCall("Step", 0.01, absl::StatusCode::kOk);
  r.RecordCall("Step", 0.02, absl::StatusCode::kOk);
  r.RecordCall("Step", 0.001, absl::StatusCode::kAborted);
  const LatencyHistogram h = r.Histograms().at("Step");
  EXPECT_TRUE(h.rpc);
  EXPECT_EQ(h.codes.at(absl::StatusCode::kOk), 2u);
  EXPECT_EQ(h.codes.at(absl::StatusCode::kAborted), 1u);
  EXPECT_EQ(h.errors, 1u);
  EXPECT_EQ(r.All().at("Step").errors, 1u);
}

}  // namespace
}  // namespace ferret::server
