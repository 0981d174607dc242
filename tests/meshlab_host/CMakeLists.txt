# A small MeshLab host for the tests: a float (or double) libmeshlab-common built from the
# vendored MeshLab 2025.07 sources (third_party/meshlab-2025.07/common), and a program that
# loads plugins the way MeshLab's GUI does (PluginManager on MeshLabApplication's
# extra-plugins folder), lists their filters and applies one to a mesh.
# SPDX-License-Identifier: GPL-3.0-or-later
cmake_minimum_required(VERSION 3.16)
project(sketchdeform_meshlab_host CXX)

set(MESHLAB_SCALAR "float" CACHE STRING "float (MeshLab2025.07) or double (MeshLab2025.07d)")
set(MESHLAB_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/../../third_party/meshlab-2025.07" CACHE PATH "vendored MeshLab")
include(${CMAKE_CURRENT_SOURCE_DIR}/../../plugin/meshlab_cpp/meshlab_build.cmake)
set(CMAKE_AUTORCC ON)
find_package(Qt5 REQUIRED COMPONENTS Core Gui Widgets OpenGL Xml Network)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(GLEW REQUIRED)
find_package(OpenGL REQUIRED)

set(C ${MESHLAB_SOURCES}/common)
file(GLOB_RECURSE COMMON_SOURCES ${C}/*.cpp)
file(GLOB_RECURSE COMMON_HEADERS ${C}/*.h)
add_library(meshlab-common SHARED ${COMMON_SOURCES} ${COMMON_HEADERS} ${C}/meshlab-common.qrc
  ${MESHLAB_SOURCES}/external/easyexif-1.0/exif.cpp)
target_include_directories(meshlab-common PUBLIC ${MESHLAB_SOURCES} ${MESHLAB_SOURCES}/vcglib
  ${MESHLAB_SOURCES}/external/easyexif-1.0)
target_compile_definitions(meshlab-common PUBLIC MESHLAB_VERSION=${MESHLAB_VERSION}
  MESHLAB_SCALAR=${MESHLAB_SCALAR})
target_compile_options(meshlab-common PRIVATE -w)
target_link_libraries(meshlab-common PUBLIC Qt5::Core Qt5::Gui Qt5::Widgets Qt5::OpenGL
  Qt5::Xml Qt5::Network Eigen3::Eigen GLEW::GLEW OpenGL::GL)

add_executable(sketchdeform_meshlab_host host.cpp ${MESHLAB_SOURCES}/vcglib/wrap/ply/plylib.cpp)
target_compile_options(sketchdeform_meshlab_host PRIVATE -w)
target_link_libraries(sketchdeform_meshlab_host PRIVATE meshlab-common)
