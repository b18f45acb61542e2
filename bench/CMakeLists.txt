add_executable(simulate_bench simulate_bench.cc)
target_link_libraries(simulate_bench PRIVATE adaptune_adaptive benchmark::benchmark)

add_executable(database_bench database_bench.cc)
target_link_libraries(database_bench PRIVATE adaptune_database benchmark::benchmark)
target_compile_definitions(database_bench PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>")
add_dependencies(database_bench adaptune)
