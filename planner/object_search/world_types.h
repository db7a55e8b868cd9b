// The shared world types (world/) under the names the object-search code uses: geometry, the
// camera, the workspace, measurements and the random generator are what planner, perception and
// the simulator all speak, so they live below all three; the model speaks of them unqualified.
#pragma once

#include "world/camera.h"
#include "world/geometry.h"
#include "world/measurement.h"
#include "world/rng.h"
#include "world/workspace.h"

namespace ferret::planner::object_search {

using world::ActionOutcome;
using world::BasePose;
using world::Box;
using world::Camera;
using world::Configuration;
using world::FetchLike;
using world::Furniture;
using world::HeadPreset;
using world::Intrinsics;
using world::kOctants;
using world::LiftLevel;
using world::MeasuredObject;
using world::Measurement;
using world::OctantCenter;
using world::OctantFaces;
using world::PreparedBox;
using world::RayHitsBox;
using world::Rng;
using world::RobotModel;
using world::RobotModelByName;
using world::StretchLike;
using world::Workspace;

}  // namespace ferret::planner::object_search
