# config/: the Archive visitor and its strict TOML reader and commented TOML writer. Depends on toml++ only.
add_library(adaptune_config toml_archive.cc tuning.cc)
target_include_directories(adaptune_config PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_link_libraries(adaptune_config PRIVATE tomlplusplus::tomlplusplus)
