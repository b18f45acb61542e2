# adaptive/: the direct model-reference adaptive controller, its reference model, metrics, regions and the
# antenna loop. Depends on plants/ and config/.
add_library(adaptune_adaptive
  closed_loop.cc
  dense_product.cc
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
# The dense product (adaptive/dense_product.h): its order of operations is fixed, so no contraction into
# fused multiply-adds whatever the flags; its four-double kernel is one file compiled for AVX2 on
# x86-64, called only where the processor has it.
set_source_files_properties(dense_product.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_sources(adaptune_adaptive PRIVATE dense_product_avx2.cc)
  set_source_files_properties(dense_product_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
  set_source_files_properties(dense_product.cc PROPERTIES COMPILE_DEFINITIONS ADAPTUNE_AVX2_KERNEL)
endif()
