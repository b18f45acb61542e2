cmake_minimum_required(VERSION 3.22)
project(adaptune VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(ADAPTUNE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ADAPTUNE_BUILD_TESTS "Build the tests" ON)
option(ADAPTUNE_BUILD_BENCH "Build the benchmarks" ON)
option(ADAPTUNE_FUZZ "Build the libFuzzer targets (clang; scripts/fuzz.sh)" OFF)
option(ADAPTUNE_PYTHON "Build the Python module (pybind11) into build/python/adaptune" ON)
# cli/, engine/ and uncertainty/ compiled as one translation unit each: their files share heavy headers
# (CLI11, nlohmann/json, Eigen), parsed once instead of once per file (TESTING.md has the figures). OFF
# for quick rebuilds while editing one of their files.
option(ADAPTUNE_UNITY_BUILD "Compile cli/, engine/ and uncertainty/ as one translation unit each" ON)
function(adaptune_unity_build target)
  if(ADAPTUNE_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
  endif()
endfunction()
if(ADAPTUNE_SANITIZE OR ADAPTUNE_FUZZ)
  # The checking build tests the C++; an instrumented extension would need the sanitizer runtime preloaded
  # into the interpreter.
  set(ADAPTUNE_PYTHON OFF)
endif()
if(ADAPTUNE_PYTHON)
  # The libraries go into the Python extension (a shared object) as well as the programs. No semantic
  # interposition: calls inside the libraries still inline as in a non-PIC build.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  add_compile_options(-fno-semantic-interposition)
endif()

add_compile_options(-Wall -Wextra -Wpedantic)
if(ADAPTUNE_SANITIZE)
  # -O1, the sanitizers' recommended level: the suite ran as fast as at -O3 (91 s against 89 s), and the
  # build took 389 s instead of 537 s on the 2-core dev machine (2026-12-12).
  set(CMAKE_C_FLAGS_RELEASE "-O1 -DNDEBUG")
  set(CMAKE_CXX_FLAGS_RELEASE "-O1 -DNDEBUG")
  # -fno-sanitize-recover: undefined behaviour aborts the test instead of printing and passing.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

if(ADAPTUNE_FUZZ)
  # Everything instrumented for coverage and checked by ASan + UBSan; fuzz/ links libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED COMPONENTS cvode)
find_package(Boost 1.71 REQUIRED)
find_package(SQLite3 REQUIRED)
# SQLite and CVODE from their static archives where Debian ships them, and the program with the C++
# runtime inside: a start of `adaptune` then maps libc and libm alone (issue 19, item 7: some users start
# it once per experiment; BENCHMARKS.md, "Start-up"). Debian's SQLite archive is not position-independent
# code: only a program can take it (the property ADAPTUNE_STATIC_SQLITE, set on `adaptune` in cli/); the
# Python module, the tests and programs that embed the installed libraries link the shared library.
option(ADAPTUNE_STATIC_DEPENDENCIES "Link SQLite, CVODE and the program's C++ runtime statically" ON)
set(ADAPTUNE_CVODE SUNDIALS::cvode)
if(ADAPTUNE_STATIC_DEPENDENCIES)
  if(TARGET SUNDIALS::cvode_static)
    set(ADAPTUNE_CVODE SUNDIALS::cvode_static)
  endif()
  find_library(ADAPTUNE_SQLITE3_ARCHIVE NAMES libsqlite3.a)
endif()
# libpq (libpq-dev): PostgreSQL knowledge bases; without it adaptune is built for SQLite alone.
find_package(PostgreSQL QUIET)
# toml++ compiled into adaptune_config (config/toml_implementation.cc), and NLopt's header alone (the
# library is loaded when an uncertainty bound first needs it): neither shared library (nor the shared C++
# runtime toml++'s needs) is loaded at every start of the program (issue 19, item 7).
find_package(tomlplusplus REQUIRED)
get_target_property(ADAPTUNE_TOML_INCLUDE tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(CLIPS REQUIRED)
# NLopt (libnlopt-cxx-dev): Debian installs two CMake configs with different target names.
find_package(NLopt CONFIG REQUIRED)
if(TARGET NLopt::nlopt_cxx)
  set(ADAPTUNE_NLOPT NLopt::nlopt_cxx)
else()
  set(ADAPTUNE_NLOPT NLopt::nlopt)
endif()
get_target_property(ADAPTUNE_NLOPT_INCLUDE ${ADAPTUNE_NLOPT} INTERFACE_INCLUDE_DIRECTORIES)

# Module order is the dependency order: config -> plants -> adaptive -> report -> cli.
add_subdirectory(config)
add_subdirectory(plants)
add_subdirectory(adaptive)
add_subdirectory(database)
add_subdirectory(uncertainty)
add_subdirectory(ilc)
add_subdirectory(engine)
add_subdirectory(report)
add_subdirectory(cli)
if(ADAPTUNE_PYTHON)
  add_subdirectory(python)
endif()

if(ADAPTUNE_FUZZ)
  add_subdirectory(fuzz)
endif()

# Install and package (docs/library.md): the program, the libraries as adaptune::NAME (adaptune::adaptune
# for all of them), the headers under include/adaptune/ (included as "engine/supervisor.h" and so on), the
# rules under share/adaptune/kb, where the installed program finds them wherever the prefix is moved.
set(adaptune_libraries adaptune_config adaptune_plants adaptune_adaptive adaptune_database
  adaptune_uncertainty adaptune_ilc adaptune_engine adaptune_report)
add_library(adaptune_all INTERFACE)
target_link_libraries(adaptune_all INTERFACE ${adaptune_libraries})
# One include prefix: <adaptune/adaptune.h> (the whole API, versioned) and <adaptune/MODULE/NAME.h>; in the
# build tree through build/include/adaptune, whose module folders link to the sources.
set(adaptune_modules config plants adaptive database uncertainty ilc engine report)
configure_file(cmake/adaptune.h.in ${PROJECT_BINARY_DIR}/include/adaptune/adaptune.h @ONLY)
foreach(folder ${adaptune_modules})
  if(NOT EXISTS ${PROJECT_BINARY_DIR}/include/adaptune/${folder})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${PROJECT_BINARY_DIR}/include/adaptune/${folder} SYMBOLIC)
  endif()
endforeach()
target_include_directories(adaptune_all INTERFACE $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(adaptune_all PROPERTIES EXPORT_NAME adaptune)
foreach(library ${adaptune_libraries})
  string(REPLACE "adaptune_" "" short ${library})
  set_target_properties(${library} PROPERTIES EXPORT_NAME ${short})
endforeach()
install(TARGETS adaptune RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS ${adaptune_libraries} adaptune_all EXPORT adaptuneTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/adaptune)
foreach(folder ${adaptune_modules})
  install(DIRECTORY ${folder}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/adaptune/${folder}
    FILES_MATCHING PATTERN "*.h")
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/include/adaptune/adaptune.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/adaptune)
install(DIRECTORY kb/ DESTINATION ${CMAKE_INSTALL_DATADIR}/adaptune/kb
  FILES_MATCHING PATTERN "*.clp" PATTERN "*.toml")
set(adaptune_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/adaptune)
install(EXPORT adaptuneTargets NAMESPACE adaptune:: DESTINATION ${adaptune_cmake_dir})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/adaptuneConfig.cmake.in ${PROJECT_BINARY_DIR}/adaptuneConfig.cmake
  INSTALL_DESTINATION ${adaptune_cmake_dir} PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/adaptuneConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/adaptuneConfig.cmake ${PROJECT_BINARY_DIR}/adaptuneConfigVersion.cmake
  cmake/FindCLIPS.cmake DESTINATION ${adaptune_cmake_dir})

if(ADAPTUNE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(ADAPTUNE_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: bench/ is not built")
  endif()
endif()
