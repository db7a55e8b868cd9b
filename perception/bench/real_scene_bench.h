// ferret-perfbench's run on the real milk scene (python3-pcl's examples): support plane,
// objects, and the carton found by a crop of its own cloud as the detector's reference image.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace ferret::perception {

// Looks for milk_cartoon_all_small_clorox.pcd and milk.pcd under `dir` and writes the run's
// figures to `*out`. Returns 0, 2 when the files are not there, 1 when they do not load or
// segment (each with a line on stderr).
int RunRealSceneBench(const std::string& dir, nlohmann::json* out);

}  // namespace ferret::perception
