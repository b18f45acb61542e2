# cli/: the adaptune program, on top of every module.
add_executable(adaptune campaign_command.cc learn_command.cc ilc_command.cc main.cc mnmv_command.cc query_command.cc simulate_command.cc supervise_command.cc test_rules_command.cc)
target_include_directories(adaptune PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(adaptune PRIVATE adaptune_engine adaptune_ilc adaptune_report CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(adaptune PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
if(ADAPTUNE_STATIC_DEPENDENCIES AND NOT ADAPTUNE_SANITIZE AND NOT ADAPTUNE_FUZZ)
  # The C++ runtime inside the program (the sanitizers need the shared one). What it loads later (NLopt
  # for `mnmv`, libpq for PostgreSQL) is C.
  target_link_options(adaptune PRIVATE -static-libstdc++ -static-libgcc)
endif()
set_target_properties(adaptune PROPERTIES ADAPTUNE_STATIC_SQLITE ON)
adaptune_unity_build(adaptune)
