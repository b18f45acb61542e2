# engine/: where experiments, rules and knowledge meet (the CLIPS bridge and learners arrive with issue 4).
add_library(adaptune_engine campaign.cc clips.cc hooke_jeeves.cc evaluator_region.cc interrupt.cc journal.cc learn_session.cc live_supervision.cc process_evaluator.cc ilc_process.cc quadratic_model.cc mnmv_session.cc rule_generation.cc rule_test.cc supervisor.cc)
target_compile_definitions(adaptune_engine PRIVATE ADAPTUNE_KB_DIR="${PROJECT_SOURCE_DIR}/kb"
  ADAPTUNE_KB_INSTALLED="${CMAKE_INSTALL_FULL_DATADIR}/adaptune/kb")
target_include_directories(adaptune_engine PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_link_libraries(adaptune_engine PUBLIC adaptune_adaptive adaptune_database adaptune_uncertainty adaptune_ilc PRIVATE nlohmann_json::nlohmann_json CLIPS::clips)
target_include_directories(adaptune_engine SYSTEM PRIVATE ${ADAPTUNE_TOML_INCLUDE})
target_compile_definitions(adaptune_engine PRIVATE TOML_HEADER_ONLY=0)
adaptune_unity_build(adaptune_engine)
# clips.h's macros stay inside clips.cc: it is compiled on its own.
set_source_files_properties(clips.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
