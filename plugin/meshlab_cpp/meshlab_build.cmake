# Settings shared by the plugin (plugin/meshlab_cpp) and the test host (tests/meshlab_host): the
# MeshLab version string and scalar its headers need (they #error without them), and how to
# compile against MeshLab 2025.07.
# SPDX-License-Identifier: GPL-3.0-or-later
if(MESHLAB_SCALAR STREQUAL "double")
  set(MESHLAB_VERSION "2025.07d")
else()
  set(MESHLAB_VERSION "2025.07")
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)   # Debian's Qt refuses non-PIC code
set(CMAKE_AUTOMOC ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
