# database/: the knowledge base in SQLite (regions, sessions, trials, frames). Depends on SQLite, and on
# the header-only nlohmann-json for its JSON columns and export / import.
add_library(adaptune_database knowledge_base.cc sqlite.cc)
target_include_directories(adaptune_database PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_link_libraries(adaptune_database PUBLIC SQLite::SQLite3 PRIVATE nlohmann_json::nlohmann_json)
