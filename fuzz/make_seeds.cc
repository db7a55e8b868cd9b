// ferret-fuzz-seeds OUT_DIR: the seed corpus of every fuzz target, from the scene suite and a
// short session on it: OUT_DIR/<target>/<name> files (session configs of every scene, first
// observations, sensor frames at two resolutions with raw and PNG images, the scene files,
// snapshots after a measurement step and a sensor step).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "client/convert/scene_convert.h"
#include "client/sensor_frame_packing.h"
#include "fuzz/fuzz_session.h"
#include "perception/depth_image.h"
#include "perception/image.h"
#include "planner/object_search/search_session.h"
#include "planner/stop_condition.h"
#include "server/convert/observation_convert.h"
#include "server/convert/point_cloud_convert.h"
#include "server/convert/sensor_frame_convert.h"
#include "server/session/session_perception.h"
#include "server/session/session_snapshot.h"
#include "server/store/snapshot_codec.h"
#include "sim/measurement_world.h"
#include "sim/scene_yaml.h"

namespace fs = std::filesystem;
using namespace ferret;

namespace {

void Write(const fs::path& dir, const std::string& name, std::string_view bytes) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << bytes;
}

int Fail(const char* what) {
  std::fprintf(stderr, "ferret-fuzz-seeds: %s\n", what);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) return Fail("usage: ferret-fuzz-seeds OUT_DIR");
  const fs::path out = argv[1];
  int written = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(FERRET_SOURCE_DIR) / "scenes")) {
    if (entry.path().extension() != ".yaml") continue;
    std::ifstream in(entry.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string name = entry.path().stem().string();
    Write(out / "scene_yaml_fuzz", name, text);
    auto scene = sim::ParseSceneYaml(text);
    if (!scene.ok()) return Fail("a scene of the suite does not parse");
    Write(out / "session_config_fuzz", name, client::SessionConfigFor(*scene).SerializeAsString());
    auto world = sim::MeasurementWorld::Create(*scene, {}, 1);
    if (!world.ok()) return Fail("a scene's world");
    Write(out / "observation_fuzz", name,
          client::ToObservation((*world)->Observe(), scene->workspace, 0).SerializeAsString());
    written += 3;
  }
  Write(out / "session_config_fuzz", "table_2_with_images",
        fuzz::FuzzConfig(true).SerializeAsString());
  for (const int stride : {8, 16}) {
    v1::Observation frame = fuzz::FuzzSensorFrame(stride);
    Write(out / "sensor_frame_fuzz", "raw_" + std::to_string(stride), frame.SerializeAsString());
    v1::Image* image = frame.mutable_sensor_frame()->mutable_image();
    perception::Image decoded{static_cast<int>(image->width()),
                              static_cast<int>(image->height()),
                              {image->data().begin(), image->data().end()}};
    image->set_encoding(v1::Image::ENCODING_PNG);
    image->set_data(perception::EncodePng(decoded));
    Write(out / "sensor_frame_fuzz", "png_" + std::to_string(stride), frame.SerializeAsString());
    // The same geometry as a raw 16-bit depth image and as a 16-bit PNG.
    auto cloud = server::FromProto(frame.sensor_frame().cloud(), {});
    if (!cloud.ok()) return Fail("the fuzz frame's cloud");
    v1::SensorFrame* f = frame.mutable_sensor_frame();
    f->clear_cloud();
    *f->mutable_depth() = client::PackDepthMono16(cloud->points, cloud->width, cloud->height);
    Write(out / "sensor_frame_fuzz", "depth16_" + std::to_string(stride),
          frame.SerializeAsString());
    f->mutable_depth()->set_encoding(v1::DepthImage::ENCODING_PNG16_MM);
    f->mutable_depth()->set_data(perception::EncodeDepthPng16(*cloud));
    Write(out / "sensor_frame_fuzz", "depth_png_" + std::to_string(stride),
          frame.SerializeAsString());
    written += 4;
  }

  // Snapshots: after one measurement step, and after one sensor step (with perception state).
  const server::DomainConfig& domain = fuzz::FuzzDomain(false);
  auto session = planner::object_search::SearchSession::Create(domain.workspace, domain.options, 7);
  if (!session.ok()) return Fail("the fuzz session");
  auto measurement = server::FromProto(fuzz::FuzzMeasurements(), domain.workspace, {});
  if (!measurement.ok()) return Fail("the fuzz measurement");
  if (!(*session)->Step(*measurement, planner::StopCondition::Simulations(50)).ok()) {
    return Fail("a step of the fuzz session");
  }
  auto snapshot = server::EncodeSessionSnapshot(nullptr, **session, {});
  if (!snapshot) return Fail("a snapshot");
  Write(out / "snapshot_fuzz", "measurement_step", *snapshot);
  auto raw = server::DecompressSnapshot(*snapshot);
  if (!raw.ok()) return Fail("decompressing a snapshot");
  Write(out / "snapshot_fuzz", "measurement_step_raw", *raw);
  auto pipeline = server::MakePerception(fuzz::FuzzConfig(false), domain, {});
  if (!pipeline.ok()) return Fail("the fuzz pipeline");
  auto frame = server::SensorFrameFromProto(fuzz::FuzzSensorFrame(8), domain.workspace, {}, {}, {});
  if (!frame.ok()) return Fail("the fuzz frame");
  if (!(*pipeline)->Process(frame->frame).ok()) return Fail("perceiving the fuzz frame");
  auto with_perception = server::EncodeSessionSnapshot(pipeline->get(), **session, {});
  if (!with_perception) return Fail("a snapshot with perception");
  Write(out / "snapshot_fuzz", "sensor_step", *with_perception);
  written += 3;
  std::printf("ferret-fuzz-seeds: %d seeds in %s\n", written + 1, out.c_str());
  return 0;
}
