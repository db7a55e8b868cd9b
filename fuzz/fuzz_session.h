// What the fuzz targets share: the session they feed (scene table_2 of the suite, as a robot's
// client configures it, with rendered target photos for the sensor-level targets), and the
// seed inputs of every target (make_seeds.cc writes them).
#pragma once

#include <cstdint>
#include <string>

#include "ferret/v1/service.pb.h"
#include "server/convert/session_config_convert.h"
#include "sim/scene.h"

namespace ferret::fuzz {

// scenes/table_2.yaml of the source tree (aborts when it does not load: a broken setup, not a
// finding).
const sim::Scene& FuzzScene();

// The session config of FuzzScene(); with `target_images`, three rendered photos of its target.
v1::SessionConfig FuzzConfig(bool target_images);

// FromProto(FuzzConfig(...)), which must succeed.
const server::DomainConfig& FuzzDomain(bool target_images);

// The first observation a robot in FuzzScene() sends: measurements, or a sensor frame cut to
// `stride`-th pixels (640 x 480 / stride) so that one run stays short.
v1::Observation FuzzMeasurements();
v1::Observation FuzzSensorFrame(int stride);

}  // namespace ferret::fuzz
