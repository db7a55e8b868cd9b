# ferret-planbench: the planner engine's benchmark program (episodes of Tiger, RockSample, Tag).
if(FERRET_BUILD_BENCHMARKS)
  add_executable(ferret-planbench planbench_main.cc)
  ferret_target_defaults(ferret-planbench)
  target_link_libraries(ferret-planbench PRIVATE ferret_planner CLI11::CLI11
                        nlohmann_json::nlohmann_json)
endif()
