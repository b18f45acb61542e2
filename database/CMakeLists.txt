# database/: the knowledge base (regions, sessions, trials, frames) in SQLite, or in a PostgreSQL database
# shared by many machines (through libpq when its header is found; the library is loaded at first use).
# Depends on SQLite, libpq (libpq-dev), and on the header-only nlohmann-json for its JSON columns and
# export / import.
if(PostgreSQL_FOUND)
  set(adaptune_postgres_source postgres.cc)
else()
  message(STATUS "libpq not found: adaptune is built without PostgreSQL knowledge bases")
  set(adaptune_postgres_source postgres_none.cc)
endif()
add_library(adaptune_database knowledge_base.cc sqlite.cc ${adaptune_postgres_source})
target_include_directories(adaptune_database PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
if(ADAPTUNE_SQLITE3_ARCHIVE)
  set(adaptune_static_sqlite "$<BOOL:$<TARGET_PROPERTY:ADAPTUNE_STATIC_SQLITE>>")
  target_link_libraries(adaptune_database PUBLIC
    "$<$<NOT:${adaptune_static_sqlite}>:SQLite::SQLite3>"
    "$<${adaptune_static_sqlite}:$<BUILD_INTERFACE:${ADAPTUNE_SQLITE3_ARCHIVE}>>")
else()
  target_link_libraries(adaptune_database PUBLIC SQLite::SQLite3)
endif()
target_link_libraries(adaptune_database PRIVATE nlohmann_json::nlohmann_json)
if(PostgreSQL_FOUND)
  # libpq's header only: the library itself is loaded (dlopen) when a PostgreSQL address is first opened.
  target_include_directories(adaptune_database PRIVATE ${PostgreSQL_INCLUDE_DIRS})
  target_link_libraries(adaptune_database PRIVATE ${CMAKE_DL_LIBS})
endif()
