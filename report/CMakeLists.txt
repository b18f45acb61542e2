# report/: SVG plots and safe result files. No dependencies.
add_library(adaptune_report files.cc svg_plot.cc table.cc)
target_include_directories(adaptune_report PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
