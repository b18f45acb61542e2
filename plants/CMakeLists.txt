# plants/: blocks, diagrams and the simulator. Depends on Eigen, SUNDIALS (CVODE) and Boost.Graph only.
add_library(adaptune_plants
  block.cc
  cvode_integrator.cc
  diagram.cc
  flexible_structure.cc linear_plants.cc
  mechanical.cc
  primitives.cc
  exact_plan.cc
  simulator.cc)
target_include_directories(adaptune_plants PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_link_libraries(adaptune_plants PUBLIC Eigen3::Eigen PRIVATE ${ADAPTUNE_CVODE} Boost::boost)
