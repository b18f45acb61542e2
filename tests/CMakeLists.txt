include(GoogleTest)

# ADAPTUNE_TEST_COST, when set, is the ctest COST of the suite's tests: ctest -j starts costly tests
# first, so the long ones do not run alone at the end.
function(adaptune_test name)
  add_executable(${name} ${name}.cc)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main GTest::gmock)
  if(ADAPTUNE_TEST_COST)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES COST ${ADAPTUNE_TEST_COST})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

adaptune_test(diagram_test adaptune_plants)
adaptune_test(mechanical_plants_test adaptune_plants)
adaptune_test(linear_plants_test adaptune_adaptive)
adaptune_test(plants_region_test adaptune_adaptive)
target_compile_definitions(plants_region_test PRIVATE EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
adaptune_test(simulator_test adaptune_adaptive)
adaptune_test(metrics_test adaptune_adaptive)
adaptune_test(antenna_test adaptune_adaptive)
adaptune_test(region_toml_test adaptune_adaptive)
adaptune_test(scenario_test adaptune_adaptive)
target_compile_definitions(scenario_test PRIVATE EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
adaptune_test(svg_plot_test adaptune_report)
adaptune_test(quadratic_model_test adaptune_engine)
adaptune_test(knowledge_base_test adaptune_database nlohmann_json::nlohmann_json)
add_executable(journal_writer journal_writer.cc)
target_link_libraries(journal_writer PRIVATE adaptune_database)
adaptune_test(journal_kill_test adaptune_database)
target_compile_definitions(journal_kill_test PRIVATE JOURNAL_WRITER="$<TARGET_FILE:journal_writer>")
add_dependencies(journal_kill_test journal_writer)
adaptune_test(clips_test adaptune_engine)
target_compile_definitions(clips_test PRIVATE
  CLIPS_PARSER_SEGV="${PROJECT_SOURCE_DIR}/fuzz/corpus/rule_file/regression-clips-parser-segv.clp")
adaptune_test(rule_test_runner_test adaptune_engine)
target_compile_definitions(rule_test_runner_test PRIVATE ADAPTUNE_KB_DIR="${PROJECT_SOURCE_DIR}/kb")
set(ADAPTUNE_TEST_COST 100)  # the SIGKILL-and-resume test is the longest of the suite
adaptune_test(learn_test adaptune_engine SQLite::SQLite3)
unset(ADAPTUNE_TEST_COST)
target_compile_definitions(learn_test PRIVATE
  $<$<OR:$<BOOL:${ADAPTUNE_SANITIZE}>,$<BOOL:${ADAPTUNE_FUZZ}>>:ADAPTUNE_CHECKING_BUILD>)

# The project's own rule tests (kb/tests/*.toml), run the way a user runs theirs.
file(GLOB rule_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/kb/tests/*.toml)
foreach(rule_test ${rule_tests})
  get_filename_component(name ${rule_test} NAME_WE)
  add_test(NAME rules.${name} COMMAND adaptune test-rules ${rule_test})
endforeach()

add_executable(ilc_rig ilc_rig.cc)
target_link_libraries(ilc_rig PRIVATE nlohmann_json::nlohmann_json)
adaptune_test(cli_test nlohmann_json::nlohmann_json)
target_compile_definitions(cli_test PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
  EVALUATORS="${CMAKE_CURRENT_SOURCE_DIR}/evaluators" KB_DIR="${PROJECT_SOURCE_DIR}/kb"
  ILC_RIG="$<TARGET_FILE:ilc_rig>")
add_dependencies(cli_test adaptune ilc_rig)
adaptune_test(own_system_test adaptune_engine nlohmann_json::nlohmann_json)
target_compile_definitions(own_system_test PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
  EVALUATORS="${CMAKE_CURRENT_SOURCE_DIR}/evaluators" KB_DIR="${PROJECT_SOURCE_DIR}/kb"
  EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
add_dependencies(own_system_test adaptune)
adaptune_test(reliability_test nlohmann_json::nlohmann_json)
target_compile_definitions(reliability_test PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
  EVALUATORS="${CMAKE_CURRENT_SOURCE_DIR}/evaluators" KB_DIR="${PROJECT_SOURCE_DIR}/kb")
add_dependencies(reliability_test adaptune)
adaptune_test(examples_test nlohmann_json::nlohmann_json)
target_compile_definitions(examples_test PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
  EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
add_dependencies(examples_test adaptune)
adaptune_test(campaign_test nlohmann_json::nlohmann_json)
target_compile_definitions(campaign_test PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
  EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples"
  $<$<OR:$<BOOL:${ADAPTUNE_SANITIZE}>,$<BOOL:${ADAPTUNE_FUZZ}>>:ADAPTUNE_CHECKING_BUILD>)
add_dependencies(campaign_test adaptune)
# The PostgreSQL knowledge base against a throwaway server (tests/pg_server.sh, the fixture "postgres",
# started before these tests and stopped after them); without the server installed they skip and say so.
if(PostgreSQL_FOUND)
  add_executable(postgres_test postgres_test.cc)
  target_include_directories(postgres_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(postgres_test PRIVATE adaptune_database PostgreSQL::PostgreSQL
    nlohmann_json::nlohmann_json GTest::gtest_main GTest::gmock)
  target_compile_definitions(postgres_test PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
    $<$<OR:$<BOOL:${ADAPTUNE_SANITIZE}>,$<BOOL:${ADAPTUNE_FUZZ}>>:ADAPTUNE_CHECKING_BUILD>)
  add_dependencies(postgres_test adaptune)
  set(adaptune_pg_dir ${CMAKE_CURRENT_BINARY_DIR}/postgres)
  add_test(NAME postgres.start COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pg_server.sh start ${adaptune_pg_dir})
  add_test(NAME postgres.stop COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pg_server.sh stop ${adaptune_pg_dir})
  set_tests_properties(postgres.start PROPERTIES FIXTURES_SETUP postgres TIMEOUT 120)
  set_tests_properties(postgres.stop PROPERTIES FIXTURES_CLEANUP postgres)
  gtest_discover_tests(postgres_test DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED postgres
    ENVIRONMENT "ADAPTUNE_TEST_PG_FILE=${adaptune_pg_dir}/url")
endif()
# The reliability drill: faults thrown at the binary, about a minute (tests/drill.sh, TESTING.md).
add_test(NAME drill COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/drill.sh $<TARGET_FILE:adaptune>)
set_tests_properties(drill PROPERTIES TIMEOUT 600 COST 200)
if(ADAPTUNE_SANITIZE OR ADAPTUNE_FUZZ)
  set_tests_properties(drill PROPERTIES ENVIRONMENT "ADAPTUNE_DRILL_QUICK=1")
endif()
# Installed and embedded (tests/install_test.sh): not in the checking build, whose libraries need the
# sanitizers' runtime in every program that links them.
if(NOT ADAPTUNE_SANITIZE AND NOT ADAPTUNE_FUZZ)
  add_test(NAME install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR}
    ${PROJECT_SOURCE_DIR})
  set_tests_properties(install PROPERTIES TIMEOUT 600 COST 100)
endif()
# What the program loads at every start (tests/startup_libraries.sh): libc and libm, when it is linked as
# cli/ links it outside the checking build.
if(ADAPTUNE_STATIC_DEPENDENCIES AND ADAPTUNE_SQLITE3_ARCHIVE AND NOT ADAPTUNE_SANITIZE AND NOT ADAPTUNE_FUZZ)
  add_test(NAME startup_libraries COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/startup_libraries.sh
    $<TARGET_FILE:adaptune>)
endif()
add_executable(live_loop live_loop.cc)
target_link_libraries(live_loop PRIVATE adaptune_adaptive nlohmann_json::nlohmann_json)
adaptune_test(live_supervision_test nlohmann_json::nlohmann_json)
target_compile_definitions(live_supervision_test PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
  LIVE_LOOP="$<TARGET_FILE:live_loop>")
add_dependencies(live_supervision_test adaptune live_loop)
adaptune_test(supervisor_test adaptune_engine)
target_compile_definitions(supervisor_test PRIVATE ADAPTUNE_KB_DIR="${PROJECT_SOURCE_DIR}/kb")
adaptune_test(mnmv_test adaptune_uncertainty)
target_compile_definitions(mnmv_test PRIVATE EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
adaptune_test(ilc_test adaptune_ilc)
# The Python module (tests/python, pytest): its functions against the command line on the same problems.
if(ADAPTUNE_PYTHON)
  add_test(NAME python COMMAND ${ADAPTUNE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python PROPERTIES TIMEOUT 900 COST 100 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;ADAPTUNE_EXE=$<TARGET_FILE:adaptune>;ADAPTUNE_SOURCE=${PROJECT_SOURCE_DIR}")
  if(PostgreSQL_FOUND)
    set_property(TEST python APPEND PROPERTY ENVIRONMENT "ADAPTUNE_TEST_PG_FILE=${adaptune_pg_dir}/url")
    set_tests_properties(python PROPERTIES FIXTURES_REQUIRED postgres)
  endif()
endif()
