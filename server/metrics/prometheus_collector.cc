#include "server/metrics/prometheus_collector.h"

#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <limits>
#include <map>
#include <string_view>
#include <utility>
#include <vector>

#include <prometheus/collectable.h>
#include <prometheus/metric_family.h>
#include <prometheus/text_serializer.h>

#include "ferret/v1/session.pb.h"
#include "server/metrics/latency_recorder.h"
#include "server/metrics/step_counters.h"
#include "server/session/session_registry.h"
#include "server/work/memory_trimmer.h"
#include "server/work/planning_pool.h"

namespace ferret::server {
namespace {

using prometheus::ClientMetric;
using prometheus::MetricFamily;
using prometheus::MetricType;

// The step phases and background writes LatencyRecorder times, each its own histogram
// `ferret_<name>_seconds`; `errors` ones also count failures in `ferret_<name>_errors_total`.
struct Phase {
  std::string_view name;
  std::string_view help;
  bool errors;
};
constexpr std::array<Phase, 15> kPhases = {{
    {"planning", "Planner search of a step (wall clock)", false},
    {"queue_wait", "Time a step waited for a planning worker", false},
    {"perception", "Perception pipeline of a sensor-frame step", false},
    {"perception_wait", "Time a sensor-frame step waited for a perception thread", false},
    {"belief_update", "Belief update before a step's search (replay excluded)", false},
    {"domain_step", "Belief update, replay and search of a step together", false},
    {"step_overhead",
     "What the server adds to a step beyond queueing, perception, belief update, replay and "
     "search: validation, conversion, the store, the reply",
     false},
    {"store_commit", "Storing a step (redo record or snapshot) before its reply", true},
    {"redo_record", "Encoding a step's redo record before it is stored", false},
    {"snapshot", "Encoding a session snapshot stored with its step", false},
    {"commit_lead", "How long before its deadline a step's redo record is stored", false},
    {"redo_intent", "Background write of a redo record while the search finishes", true},
    {"step_completion", "Background write of a step's complete row after its reply", true},
    {"checkpoint", "Background snapshot of a session whose steps were stored as redo", true},
    {"checkpoint_deferred", "A background snapshot that gave way to a step", false},
}};

constexpr std::array<std::pair<v1::SessionState, std::string_view>, 7> kStates = {{
    {v1::SESSION_STATE_WAITING, "waiting"},
    {v1::SESSION_STATE_PLANNING, "planning"},
    {v1::SESSION_STATE_PAUSED, "paused"},
    {v1::SESSION_STATE_DONE, "done"},
    {v1::SESSION_STATE_CLOSED, "closed"},
    {v1::SESSION_STATE_RESTORING, "restoring"},
    {v1::SESSION_STATE_FAILED, "failed"},
}};

// "PLANNER_KIND_GPOMCP_UCB1" -> "gpomcp_ucb1", the name sessions and ferret-bench use.
std::string PlannerLabel(v1::PlannerKind kind) {
  if (kind == v1::PLANNER_KIND_UNSPECIFIED) kind = v1::PLANNER_KIND_GPOMCP;
  std::string name = v1::PlannerKind_Name(kind);
  constexpr std::string_view kPrefix = "PLANNER_KIND_";
  if (name.rfind(kPrefix, 0) == 0) name.erase(0, kPrefix.size());
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return name;
}

// absl's code names are gRPC's: "OK", "NOT_FOUND", ...
std::string CodeLabel(absl::StatusCode code) {
  std::string name = absl::StatusCodeToString(code);
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) {
    return c == ' ' ? '_' : static_cast<char>(std::toupper(c));
  });
  return name;
}

MetricFamily Family(std::string name, std::string_view help, MetricType type) {
  MetricFamily f;
  f.name = std::move(name);
  f.help = std::string(help);
  f.type = type;
  return f;
}

ClientMetric Value(MetricType type, double value, std::vector<ClientMetric::Label> labels = {}) {
  ClientMetric m;
  m.label = std::move(labels);
  if (type == MetricType::Counter) {
    m.counter.value = value;
  } else {
    m.gauge.value = value;
  }
  return m;
}

ClientMetric Histogram(const LatencyHistogram& h, std::vector<ClientMetric::Label> labels = {}) {
  ClientMetric m;
  m.label = std::move(labels);
  m.histogram.sample_count = h.count;
  m.histogram.sample_sum = h.sum;
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < kBucketBounds.size(); ++i) {
    cumulative += h.buckets[i];
    m.histogram.bucket.push_back({cumulative, kBucketBounds[i]});
  }
  m.histogram.bucket.push_back({h.count, std::numeric_limits<double>::infinity()});
  return m;
}

double SecondsSinceEpoch(std::chrono::system_clock::time_point t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}

std::uint64_t FileBytes(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : 0;
}

class Collector final : public prometheus::Collectable {
 public:
  explicit Collector(MetricsSources sources) : s_(std::move(sources)) {}

  std::vector<MetricFamily> Collect() const override {
    std::vector<MetricFamily> out;
    const std::map<std::string, LatencyHistogram> latencies = s_.latencies->Histograms();
    Info(&out);
    Calls(latencies, &out);
    Phases(latencies, &out);
    Work(&out);
    Sessions(&out);
    Process(&out);
    return out;
  }

 private:
  void Info(std::vector<MetricFamily>* out) const {
    auto info =
        Family("ferret_build_info", "The running ferretd's version (always 1)", MetricType::Gauge);
    info.metric.push_back(Value(MetricType::Gauge, 1.0, {{"version", s_.version}}));
    out->push_back(std::move(info));
  }

  static void Calls(const std::map<std::string, LatencyHistogram>& all,
                    std::vector<MetricFamily>* out) {
    auto calls = Family("ferret_rpc_requests_total",
                        "Finished RPCs by method and status code (Connect.step: one step on a "
                        "Connect stream)",
                        MetricType::Counter);
    auto durations =
        Family("ferret_rpc_duration_seconds", "Time from an RPC's arrival to its answer, by method",
               MetricType::Histogram);
    for (const auto& [name, h] : all) {
      if (!h.rpc) continue;
      for (const auto& [code, n] : h.codes) {
        calls.metric.push_back(Value(MetricType::Counter, static_cast<double>(n),
                                     {{"code", CodeLabel(code)}, {"method", name}}));
      }
      durations.metric.push_back(Histogram(h, {{"method", name}}));
    }
    out->push_back(std::move(calls));
    out->push_back(std::move(durations));
  }

  static void Phases(const std::map<std::string, LatencyHistogram>& all,
                     std::vector<MetricFamily>* out) {
    for (const Phase& p : kPhases) {
      const auto it = all.find(std::string(p.name));
      const LatencyHistogram h = it == all.end() ? LatencyHistogram{} : it->second;
      const std::string base = "ferret_" + std::string(p.name);
      auto f = Family(base + "_seconds", p.help, MetricType::Histogram);
      f.metric.push_back(Histogram(h));
      out->push_back(std::move(f));
      if (p.errors) {
        auto e =
            Family(base + "_errors_total", std::string(p.help) + ": failures", MetricType::Counter);
        e.metric.push_back(Value(MetricType::Counter, static_cast<double>(h.errors)));
        out->push_back(std::move(e));
      }
    }
  }

  void Work(std::vector<MetricFamily>* out) const {
    const StepCounters& c = *s_.counters;
    auto steps = Family("ferret_steps_total", "Steps planned and answered", MetricType::Counter);
    steps.metric.push_back(
        Value(MetricType::Counter, static_cast<double>(StepCounters::Read(c.steps))));
    out->push_back(std::move(steps));
    auto replayed =
        Family("ferret_steps_resent_total", "Resent steps answered again from the stored reply",
               MetricType::Counter);
    replayed.metric.push_back(
        Value(MetricType::Counter, static_cast<double>(StepCounters::Read(c.replayed_steps))));
    out->push_back(std::move(replayed));
    auto sims = Family("ferret_simulations_total",
                       "Planner simulations: fresh ones from the root belief, and stored "
                       "histories replayed after new objects appeared (GPOMCP's reuse)",
                       MetricType::Counter);
    sims.metric.push_back(Value(MetricType::Counter,
                                static_cast<double>(StepCounters::Read(c.simulations_fresh)),
                                {{"kind", "fresh"}}));
    sims.metric.push_back(Value(MetricType::Counter,
                                static_cast<double>(StepCounters::Read(c.simulations_replayed)),
                                {{"kind", "replayed"}}));
    out->push_back(std::move(sims));

    auto workers = Family("ferret_planning_workers", "Planning worker threads", MetricType::Gauge);
    workers.metric.push_back(Value(MetricType::Gauge, s_.pool->workers()));
    out->push_back(std::move(workers));
    auto in_flight =
        Family("ferret_planning_in_flight", "Steps being planned now", MetricType::Gauge);
    in_flight.metric.push_back(Value(MetricType::Gauge, s_.pool->in_flight()));
    out->push_back(std::move(in_flight));
    auto queued =
        Family("ferret_planning_queued", "Steps waiting for a planning worker", MetricType::Gauge);
    queued.metric.push_back(Value(MetricType::Gauge, s_.pool->queued()));
    out->push_back(std::move(queued));
  }

  void Sessions(std::vector<MetricFamily>* out) const {
    std::map<std::pair<std::string, std::string_view>, int> counts;
    for (const auto& [key, n] : s_.registry->Census()) {
      for (const auto& [value, label] : kStates) {
        if (value == key.second) counts[{PlannerLabel(key.first), label}] += n;
      }
    }
    auto f = Family("ferret_sessions",
                    "Sessions in memory by state and planner (closed ones until evicted)",
                    MetricType::Gauge);
    for (v1::PlannerKind kind : {v1::PLANNER_KIND_GPOMCP, v1::PLANNER_KIND_GPOMCP_UCB1,
                                 v1::PLANNER_KIND_POMCP_F, v1::PLANNER_KIND_POMCP}) {
      const std::string planner = PlannerLabel(kind);
      for (const auto& [value, label] : kStates) {
        const auto it = counts.find({planner, label});
        f.metric.push_back(Value(MetricType::Gauge, it == counts.end() ? 0 : it->second,
                                 {{"planner", planner}, {"state", std::string(label)}}));
      }
    }
    out->push_back(std::move(f));

    if (!s_.store_path.empty()) {
      auto store = Family("ferret_store_size_bytes",
                          "The session store on disk (SQLite file and its write-ahead log)",
                          MetricType::Gauge);
      store.metric.push_back(
          Value(MetricType::Gauge,
                static_cast<double>(FileBytes(s_.store_path) + FileBytes(s_.store_path + "-wal"))));
      out->push_back(std::move(store));
    }
    auto restore =
        Family("ferret_restore_seconds",
               "How long the start-up restore of every stored session took", MetricType::Gauge);
    restore.metric.push_back(Value(MetricType::Gauge, s_.restore_seconds));
    out->push_back(std::move(restore));
    auto restored =
        Family("ferret_restored_sessions", "Sessions read back at start-up", MetricType::Gauge);
    restored.metric.push_back(Value(MetricType::Gauge, s_.restored_sessions));
    out->push_back(std::move(restored));
  }

  void Process(std::vector<MetricFamily>* out) const {
    auto rss =
        Family("process_resident_memory_bytes", "Resident memory size in bytes", MetricType::Gauge);
    rss.metric.push_back(Value(MetricType::Gauge, static_cast<double>(ResidentBytes())));
    out->push_back(std::move(rss));
    auto start =
        Family("process_start_time_seconds",
               "Start time of the process since the Unix epoch in seconds", MetricType::Gauge);
    start.metric.push_back(Value(MetricType::Gauge, SecondsSinceEpoch(s_.started)));
    out->push_back(std::move(start));
  }

  MetricsSources s_;
};

}  // namespace

std::shared_ptr<prometheus::Collectable> MakeMetricsCollector(MetricsSources sources) {
  return std::make_shared<Collector>(std::move(sources));
}

std::string RenderMetrics(const prometheus::Collectable& collector) {
  return prometheus::TextSerializer().Serialize(collector.Collect());
}

}  // namespace ferret::server
