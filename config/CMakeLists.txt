# config/: the Archive visitor and its strict TOML reader and commented TOML writer. Depends on toml++ only (its
# implementation compiled into this library, toml_implementation.cc: nothing to link).
add_library(adaptune_config toml_archive.cc toml_implementation.cc tuning.cc)
target_include_directories(adaptune_config PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_include_directories(adaptune_config SYSTEM PRIVATE ${ADAPTUNE_TOML_INCLUDE})
target_compile_definitions(adaptune_config PRIVATE TOML_HEADER_ONLY=0)
