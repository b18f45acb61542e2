# python/: the adaptune module (docs/python.md). build/python/adaptune holds the package: the pure-Python
# layer (adaptune/__init__.py) beside the compiled part (_core), so `PYTHONPATH=build/python` imports it.
# Debian's interpreter is the one built against (another python3 may come first on PATH).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(adaptune_python_dir ${PROJECT_BINARY_DIR}/python/adaptune)
# NO_EXTRAS: no link-time optimisation of the whole library set into the module (minutes of serial
# linking on the 2-core machine; the work is in the libraries, compiled at -O3 already).
pybind11_add_module(adaptune_python MODULE NO_EXTRAS adaptune_module.cc)
set_target_properties(adaptune_python PROPERTIES OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${adaptune_python_dir})
target_link_libraries(adaptune_python PRIVATE adaptune_all nlohmann_json::nlohmann_json)
configure_file(adaptune/__init__.py ${adaptune_python_dir}/__init__.py COPYONLY)
set(ADAPTUNE_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)

# Installed beside Debian's own modules under the prefix: P/lib/python3/dist-packages/adaptune.
set(ADAPTUNE_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
  "Where `cmake --install` puts the Python package, relative to the prefix")
install(TARGETS adaptune_python LIBRARY DESTINATION ${ADAPTUNE_PYTHON_INSTALL_DIR}/adaptune)
install(FILES adaptune/__init__.py DESTINATION ${ADAPTUNE_PYTHON_INSTALL_DIR}/adaptune)
