#include "server/session/session_perception.h"

#include <algorithm>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "perception/image.h"

namespace ferret::server {

absl::StatusOr<std::unique_ptr<perception::Pipeline>> MakePerception(
    const v1::SessionConfig& config, const DomainConfig& d, const PerceptionSetup& setup) {
  std::vector<perception::Image> targets;
  for (int i = 0; i < config.target().images_size(); ++i) {
    auto image =
        perception::DecodeImage(config.target().images(i), perception::ImageEncoding::kPng, 0, 0);
    if (!image.ok()) {
      return absl::InvalidArgumentError(
          fmt::format("target.images[{}]: {}", i, std::string(image.status().message())));
    }
    targets.push_back(*std::move(image));
  }
  perception::PipelineOptions options;
  if (!setup.semantic.model_path.empty() && !config.target().class_name().empty()) {
    const auto& names = setup.semantic.class_names;
    if (std::find(names.begin(), names.end(), config.target().class_name()) == names.end()) {
      return absl::InvalidArgumentError(fmt::format(
          "target.class_name '{}' is not a class of the server's semantic model ({} classes, "
          "e.g. '{}'); leave it empty to detect with the target images alone",
          config.target().class_name(), names.size(), names.empty() ? "" : names.front()));
    }
    options.semantic = setup.semantic;
    options.target_class = config.target().class_name();
  }
  auto pipeline = perception::Pipeline::Create(d.workspace, options, targets);
  if (!pipeline.ok()) {
    return absl::Status(pipeline.status().code(),
                        fmt::format("perception: {}", std::string(pipeline.status().message())));
  }
  return pipeline;
}

}  // namespace ferret::server
