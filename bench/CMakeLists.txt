add_executable(simulate_bench simulate_bench.cc)
target_link_libraries(simulate_bench PRIVATE adaptune_adaptive benchmark::benchmark)

add_executable(database_bench database_bench.cc)
target_link_libraries(database_bench PRIVATE adaptune_database benchmark::benchmark)
target_compile_definitions(database_bench PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>")
add_dependencies(database_bench adaptune)

add_executable(learn_bench learn_bench.cc)
target_link_libraries(learn_bench PRIVATE adaptune_engine benchmark::benchmark)

set(adaptune_nlopt ${ADAPTUNE_NLOPT})
if(adaptune_nlopt)
  add_executable(optimizer_comparison optimizer_comparison.cc)
  target_link_libraries(optimizer_comparison PRIVATE adaptune_engine ${adaptune_nlopt})
  add_executable(data_profile data_profile.cc)
  target_link_libraries(data_profile PRIVATE adaptune_engine ${adaptune_nlopt})
else()
  message(STATUS "NLopt not found: bench/optimizer_comparison is not built")
endif()

add_executable(supervisor_bench supervisor_bench.cc)
target_link_libraries(supervisor_bench PRIVATE adaptune_engine benchmark::benchmark)

add_executable(mnmv_bench mnmv_bench.cc)
target_link_libraries(mnmv_bench PRIVATE adaptune_uncertainty benchmark::benchmark)

add_executable(ilc_bench ilc_bench.cc)
target_link_libraries(ilc_bench PRIVATE adaptune_ilc benchmark::benchmark)
