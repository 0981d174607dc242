# sketchdeform's MeshLab filter plugin, built out of MeshLab's tree against the vendored
# MeshLab 2025.07 headers (third_party/meshlab-2025.07) and a libmeshlab-common.so:
#   double (pymeshlab, MeshLab2025.07d): the pymeshlab wheel's lib/libmeshlab-common.so
#   float  (the default MeshLab2025.07 download): a float libmeshlab-common (e.g. tests/meshlab_host)
# `sketchdeform build-plugin` runs this; see README "MeshLab".
# SPDX-License-Identifier: GPL-3.0-or-later
cmake_minimum_required(VERSION 3.16)
project(filter_sketchdeform CXX)

set(MESHLAB_SCALAR "double" CACHE STRING "double (pymeshlab, MeshLab2025.07d) or float (MeshLab2025.07)")
set(MESHLAB_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/../../third_party/meshlab-2025.07" CACHE PATH "vendored MeshLab headers")
set(MESHLAB_COMMON_LIB "" CACHE FILEPATH "libmeshlab-common.so of the matching precision")
set(MESHLAB_QT_LIBDIR "" CACHE PATH "folder of the Qt5 libraries MeshLab uses (empty: the system's)")

if(NOT MESHLAB_COMMON_LIB)
  message(FATAL_ERROR "set MESHLAB_COMMON_LIB to a libmeshlab-common.so")
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/meshlab_build.cmake)

find_package(Qt5 REQUIRED COMPONENTS Core Gui Widgets OpenGL Xml)
find_package(Eigen3 REQUIRED NO_MODULE)

find_package(OpenGL REQUIRED)

# the filters (pymeshlab and the GUI) and the Sketch Deform edit tool (the GUI only: MeshLab's
# edit tools draw on its 3D view), one build
add_library(filter_sketchdeform MODULE
  filter_sketchdeform.cpp filter_sketchdeform.h sketchdeform_bridge.cpp sketchdeform_bridge.h
  ${MESHLAB_SOURCES}/vcglib/wrap/ply/plylib.cpp)
add_library(edit_sketchdeform MODULE
  edit_sketchdeform.cpp edit_sketchdeform.h sketchdeform_bridge.cpp sketchdeform_bridge.h)

foreach(target filter_sketchdeform edit_sketchdeform)
  target_include_directories(${target} PRIVATE
    ${MESHLAB_SOURCES} ${MESHLAB_SOURCES}/vcglib ${MESHLAB_SOURCES}/common)
  target_compile_definitions(${target} PRIVATE
    MESHLAB_VERSION=${MESHLAB_VERSION} MESHLAB_SCALAR=${MESHLAB_SCALAR})
  target_compile_options(${target} PRIVATE -w)
  if(MESHLAB_QT_LIBDIR)
    # link the very Qt that the host loads (pymeshlab's wheel ships its own)
    target_include_directories(${target} PRIVATE
      $<TARGET_PROPERTY:Qt5::Core,INTERFACE_INCLUDE_DIRECTORIES>
      $<TARGET_PROPERTY:Qt5::Gui,INTERFACE_INCLUDE_DIRECTORIES>
      $<TARGET_PROPERTY:Qt5::Widgets,INTERFACE_INCLUDE_DIRECTORIES>
      $<TARGET_PROPERTY:Qt5::OpenGL,INTERFACE_INCLUDE_DIRECTORIES>
      $<TARGET_PROPERTY:Qt5::Xml,INTERFACE_INCLUDE_DIRECTORIES>)
    target_link_libraries(${target} PRIVATE Eigen3::Eigen ${MESHLAB_COMMON_LIB}
      ${MESHLAB_QT_LIBDIR}/libQt5OpenGL.so.5 ${MESHLAB_QT_LIBDIR}/libQt5Widgets.so.5
      ${MESHLAB_QT_LIBDIR}/libQt5Xml.so.5 ${MESHLAB_QT_LIBDIR}/libQt5Gui.so.5
      ${MESHLAB_QT_LIBDIR}/libQt5Core.so.5)
  else()
    target_link_libraries(${target} PRIVATE Eigen3::Eigen ${MESHLAB_COMMON_LIB}
      Qt5::Core Qt5::Gui Qt5::Widgets Qt5::OpenGL Qt5::Xml)
  endif()
  # no RUNPATH: the host (pymeshlab, MeshLab) has libmeshlab-common and Qt loaded already
  set_target_properties(${target} PROPERTIES SKIP_BUILD_RPATH ON INSTALL_RPATH ""
    LINK_FLAGS "-Wl,--no-undefined")
endforeach()
target_link_libraries(edit_sketchdeform PRIVATE OpenGL::GL)

# the compiled kernels (sketchdeform/compiled.py): plain C++17, no MeshLab, no Qt
add_library(sketchdeform_kernels MODULE kernels.cpp)
set_target_properties(sketchdeform_kernels PROPERTIES CXX_STANDARD 17 CXX_VISIBILITY_PRESET hidden
  LINK_FLAGS "-Wl,--no-undefined")
# no fused multiply-adds: the kernels' sums are numpy's, rounded the same
target_compile_options(sketchdeform_kernels PRIVATE -O3 -ffp-contract=off -Wall -Wextra)
