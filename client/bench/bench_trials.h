// The trials of one ferret-bench run: which (scene, planner, trial) cells there are, which a
// results file already holds, and running the rest as concurrent sessions against ferretd.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "client/connection.h"
#include "client/sensor_frame_packing.h"
#include "sim/scene.h"

namespace ferret::client::bench {

// What every trial of the run shares.
struct BenchRun {
  std::vector<sim::Scene> scenes;
  std::vector<std::string> planners;
  int trials = 5;
  std::uint64_t seed = 1;       // trial t uses world and session seed + t
  double budget_seconds = 1.0;  // used when budget_sims is 0
  std::uint64_t budget_sims = 0;
  bool sensor_frames = false;                            // --mode sensor
  FrameGeometry frame_geometry = FrameGeometry::kCloud;  // --frames
  std::string budget_tag;            // "1s", "5000sims", "...-sensor": part of every key
  ConnectionOptions connection;      // token, TLS; the server is one of `servers`
  std::vector<std::string> servers;  // trial workers take them in turn
};

struct Job {
  std::size_t scene = 0;
  std::string planner;
  int trial = 0;
  std::string key;  // scene|planner|trial|budget tag|seed
};

// Every (scene, planner, trial) cell of `run`, in report order.
std::vector<Job> AllJobs(const BenchRun& run);

// The finished trials in a JSONL results file, by key (a missing file: none; a line cut by an
// interrupted write is skipped, so that trial runs again).
std::map<std::string, nlohmann::json> LoadFinishedTrials(const std::string& results_file);

// Runs `todo` on `concurrency` workers, appending each finished trial to `results_file` and
// to `done`, with a progress line on stderr. Returns the number of trials that failed.
int RunTrials(const BenchRun& run, const std::vector<Job>& todo, int concurrency,
              const std::string& results_file, std::map<std::string, nlohmann::json>& done);

}  // namespace ferret::client::bench
