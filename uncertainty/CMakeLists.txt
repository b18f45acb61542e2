# uncertainty/: Lim's minimum norm model-validating uncertainty (LFT algebra, the closed form per
# frequency, frequency-response data). Depends on Eigen and NLopt (the null-space freedom phi; its C library is
# loaded at first use, uncertainty/nlopt_library.h).
add_library(adaptune_uncertainty dft.cc frequency_data.cc lft.cc mnmv.cc nlopt_library.cc overbound.cc time_history.cc)
target_include_directories(adaptune_uncertainty PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/adaptune>)
target_link_libraries(adaptune_uncertainty PUBLIC Eigen3::Eigen adaptune_config PRIVATE ${CMAKE_DL_LIBS} nlohmann_json::nlohmann_json)
target_include_directories(adaptune_uncertainty SYSTEM PRIVATE ${ADAPTUNE_NLOPT_INCLUDE})
adaptune_unity_build(adaptune_uncertainty)
