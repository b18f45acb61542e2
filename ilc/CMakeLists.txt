# ilc/: iterative learning control in the repetition domain (Beigi, Li & Longman): the generalized
# secant learner with Barnes' rejection, the P-type and model-inverse laws, the built-in plants as
# repetitions. Depends on plants/.
add_library(adaptune_ilc ilc.cc)
target_include_directories(adaptune_ilc PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_link_libraries(adaptune_ilc PUBLIC adaptune_plants Eigen3::Eigen)
