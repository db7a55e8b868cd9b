// The server's Prometheus metrics, read from what it already keeps at each scrape (nothing is
// counted twice): calls by method and status code, latency histograms of every RPC and step
// phase (LatencyRecorder), steps and simulations (StepCounters), sessions by state and planner
// (SessionRegistry), the planning pool, the store's size, the last restore, the process' RSS.
//
// Names follow Prometheus' conventions: `ferret_` prefix, base units (`_seconds`, `_bytes`),
// `_total` for counters, one family per quantity with labels for its parts; the process'
// memory and start time use the standard `process_` names every exporter shares. Every family
// the server has is present from the first scrape (zero before anything happened), so a
// dashboard's query never has nothing to show. README "Monitoring" lists them.
#pragma once

#include <chrono>
#include <memory>
#include <string>

namespace prometheus {
class Collectable;
}

namespace ferret::server {

class LatencyRecorder;
struct StepCounters;
class SessionRegistry;
class PlanningPool;

// What a scrape reads; the pointers are borrowed and must outlive the collector.
struct MetricsSources {
  const LatencyRecorder* latencies = nullptr;
  const StepCounters* counters = nullptr;
  const SessionRegistry* registry = nullptr;
  const PlanningPool* pool = nullptr;
  std::string store_path;  // SQLite: its size with the write-ahead log's; "": no size gauge
  std::string version;
  std::chrono::system_clock::time_point started;
  double restore_seconds = 0.0;  // the start-up restore of every session
  int restored_sessions = 0;
};

std::shared_ptr<prometheus::Collectable> MakeMetricsCollector(MetricsSources sources);

// The text exposition format (version 0.0.4) of one scrape, as /metrics serves it.
std::string RenderMetrics(const prometheus::Collectable& collector);

}  // namespace ferret::server
