// planner/ and perception/ must not pull gRPC in, not even transitively through a shared
// library. This binary links only ferret_planner and ferret_perception; it lists the shared
// objects the dynamic loader mapped and fails on any gRPC one.
#include <link.h>

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "perception/point_cloud.h"
#include "planner/stop_condition.h"
#include "world/rng.h"

namespace {

std::vector<std::string> LoadedObjects() {
  std::vector<std::string> names;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* data) {
        static_cast<std::vector<std::string>*>(data)->emplace_back(info->dlpi_name ? info->dlpi_name
                                                                                   : "");
        return 0;
      },
      &names);
  return names;
}

TEST(LayeringTest, PlannerAndPerceptionLoadNoGrpc) {
  // Touch both libraries so that the linker keeps them.
  ferret::world::Rng rng(1);
  const ferret::planner::StopCondition stop = ferret::planner::StopCondition::Simulations(1);
  EXPECT_FALSE(stop.ShouldStop(0));
  ferret::perception::PointCloud cloud;
  cloud.points.emplace_back(0.f, 0.f, static_cast<float>(rng.Uniform01()));
  ASSERT_TRUE(cloud.Validate({}).ok());

  const std::vector<std::string> loaded = LoadedObjects();
  ASSERT_FALSE(loaded.empty());
  bool saw_libc = false;
  for (const std::string& name : loaded) {
    EXPECT_EQ(name.find("libgrpc"), std::string::npos) << name << " is loaded";
    EXPECT_EQ(name.find("libgpr"), std::string::npos) << name << " is loaded";
    saw_libc = saw_libc || name.find("libc.so") != std::string::npos;
  }
  // The listing itself works: the C library is always there.
  EXPECT_TRUE(saw_libc);
}

}  // namespace
