# uncertainty/: Lim's minimum norm model-validating uncertainty (LFT algebra, the closed form per
# frequency, frequency-response data). Depends on Eigen and NLopt (the null-space freedom phi).
add_library(adaptune_uncertainty dft.cc frequency_data.cc lft.cc mnmv.cc overbound.cc time_history.cc)
target_include_directories(adaptune_uncertainty PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_link_libraries(adaptune_uncertainty PUBLIC Eigen3::Eigen adaptune_config PRIVATE ${ADAPTUNE_NLOPT} nlohmann_json::nlohmann_json)
