# Finds CLIPS 6.30 (Debian's libclips-dev ships a static library and headers, no CMake or pkg-config files).
# Defines CLIPS::clips. Only engine/ links it; only engine/'s .cc files include clips.h.
find_path(CLIPS_INCLUDE_DIR NAMES clips/clips.h)
find_library(CLIPS_LIBRARY NAMES clips libclips.a)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CLIPS REQUIRED_VARS CLIPS_LIBRARY CLIPS_INCLUDE_DIR)
if(CLIPS_FOUND AND NOT TARGET CLIPS::clips)
  add_library(CLIPS::clips UNKNOWN IMPORTED)
  set_target_properties(CLIPS::clips PROPERTIES
    IMPORTED_LOCATION "${CLIPS_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${CLIPS_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES m)
endif()
mark_as_advanced(CLIPS_INCLUDE_DIR CLIPS_LIBRARY)
