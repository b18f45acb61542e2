# libFuzzer targets for every parser of user input that exists so far (scripts/fuzz.sh builds and runs
# them with clang; the seed corpora are in corpus/).
foreach(target region_toml scenario_toml frequency_json time_history_csv trajectory_csv ilc_reply evaluator_region evaluator_reply import_json rule_file)
  add_executable(${target}_fuzz ${target}_fuzz.cc)
  target_link_libraries(${target}_fuzz PRIVATE adaptune_engine)
  target_link_options(${target}_fuzz PRIVATE -fsanitize=fuzzer)
endforeach()
