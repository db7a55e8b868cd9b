# ferret-planbench: the planner engine's benchmark program (episodes of Tiger, RockSample, Tag).
if(FERRET_BUILD_BENCHMARKS)
  add_executable(ferret-planbench planbench_main.cc)
  ferret_target_defaults(ferret-planbench)
  target_link_libraries(ferret-planbench PRIVATE ferret_planner CLI11::CLI11
                        nlohmann_json::nlohmann_json)

  # ferret-searchbench: GPOMCP and its baselines on the measurement-level world.
  add_executable(ferret-searchbench searchbench_main.cc search_trials.cc search_report.cc)
  ferret_target_defaults(ferret-searchbench)
  target_link_libraries(ferret-searchbench PRIVATE ferret_planner ferret_sim CLI11::CLI11
                        nlohmann_json::nlohmann_json)
endif()
