# engine/: where experiments, rules and knowledge meet (the CLIPS bridge and learners arrive with issue 4).
add_library(adaptune_engine journal.cc)
target_include_directories(adaptune_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(adaptune_engine PUBLIC adaptune_adaptive adaptune_database PRIVATE nlohmann_json::nlohmann_json)
