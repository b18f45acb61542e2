# Programs that embed adaptune, one per use (docs/library.md): the online supervisor inside a loop of
# their own, a learning session with a C++ callable as the evaluator, one simulation, learning control of
# a callable plant, uncertainty bounds, and read-only queries of the knowledge base.
#   cmake -S examples/embed -B embed-build -DCMAKE_PREFIX_PATH=/where/adaptune/is/installed
#   cmake --build embed-build && embed-build/supervised_loop adaptune.sqlite
cmake_minimum_required(VERSION 3.22)
project(adaptune_embed LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(adaptune 0.1 REQUIRED)
foreach(program supervised_loop learn_with_callable simulate_region ilc_callable bounds query_kb)
  add_executable(${program} ${program}.cc)
  target_link_libraries(${program} PRIVATE adaptune::adaptune)
  # The rules of the installed adaptune, unless $ADAPTUNE_KB says otherwise.
  target_compile_definitions(${program} PRIVATE ADAPTUNE_RULES="${adaptune_RULES_DIR}")
endforeach()
