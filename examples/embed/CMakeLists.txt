# A program that embeds adaptune: the online supervisor inside its own loop, against a knowledge base.
#   cmake -S examples/embed -B embed-build -DCMAKE_PREFIX_PATH=/where/adaptune/is/installed
#   cmake --build embed-build && embed-build/supervised_loop adaptune.sqlite
cmake_minimum_required(VERSION 3.22)
project(adaptune_embed LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(adaptune 0.1 REQUIRED)
add_executable(supervised_loop supervised_loop.cc)
target_link_libraries(supervised_loop PRIVATE adaptune::adaptune)
# The rules of the installed adaptune, unless $ADAPTUNE_KB says otherwise.
target_compile_definitions(supervised_loop PRIVATE ADAPTUNE_RULES="${adaptune_RULES_DIR}")
