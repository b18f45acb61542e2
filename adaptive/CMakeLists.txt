# adaptive/: the direct model-reference adaptive controller, its reference model, metrics, regions and the
# antenna loop. Depends on plants/ and config/.
add_library(adaptune_adaptive
  closed_loop.cc
  disturbance.cc
  fused_loop.cc
  scenario.cc
  metrics.cc
  mrac.cc
  pid.cc
  reference_model.cc
  region.cc)
target_include_directories(adaptune_adaptive PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_link_libraries(adaptune_adaptive PUBLIC adaptune_plants adaptune_config)
