# drift::viz — the in-situ viewer (VTK off-screen rendering on rank 0). It reads the
# core through the Engine interface and gather_frame, and is optional: a build
# without VTK builds and runs everything else, and `drift run` says frames are off.
option(DRIFT_ENABLE_VIZ "Build the VTK viewer when VTK is found" ON)
set(DRIFT_HAVE_VIZ OFF PARENT_SCOPE)
if(NOT DRIFT_ENABLE_VIZ)
  message(STATUS "drift: viewer OFF (DRIFT_ENABLE_VIZ=OFF)")
  return()
endif()
set(_drift_vtk_components
  CommonCore CommonDataModel RenderingCore RenderingOpenGL2 RenderingAnnotation
  RenderingFreeType InteractionStyle IOImage IOXML IOParallelXML ParallelMPI
  ChartsCore ViewsContext2D RenderingContextOpenGL2)
find_package(VTK 9 QUIET COMPONENTS ${_drift_vtk_components})
# Where ParaView is installed (Debian's python3-paraview conflicts with libvtk9-dev), the
# VTK that ParaView ships (paraview-dev) serves as well.
if(NOT VTK_FOUND)
  file(GLOB _drift_paraview_vtk LIST_DIRECTORIES true
       /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/paraview-*/vtk /usr/lib/cmake/paraview-*/vtk)
  if(_drift_paraview_vtk)
    unset(VTK_DIR CACHE)
    find_package(VTK 9 QUIET COMPONENTS ${_drift_vtk_components} PATHS ${_drift_paraview_vtk} NO_DEFAULT_PATH)
  endif()
endif()
find_package(X11 QUIET)
# The charts read CSV with libcsv (Debian: libcsv-dev).
find_path(DRIFT_CSV_INCLUDE_DIR csv.h)
find_library(DRIFT_CSV_LIBRARY csv)
if(NOT VTK_FOUND OR NOT X11_FOUND)
  message(STATUS "drift: viewer OFF (VTK 9 with rendering, or X11, not found: install libvtk9-dev, or "
                 "paraview-dev where ParaView is installed)")
  return()
endif()
if(NOT DRIFT_CSV_INCLUDE_DIR OR NOT DRIFT_CSV_LIBRARY)
  message(STATUS "drift: viewer OFF (libcsv, which the charts read CSV with, not found: install libcsv-dev)")
  return()
endif()
message(STATUS "drift: viewer ON (VTK ${VTK_VERSION} from ${VTK_DIR})")
set(DRIFT_HAVE_VIZ ON PARENT_SCOPE)

add_library(drift_viz STATIC src/charts.cpp src/display.cpp src/frame_renderer.cpp src/pvtu_writer.cpp src/viewer.cpp)
add_library(drift::viz ALIAS drift_viz)
set_target_properties(drift_viz PROPERTIES EXPORT_NAME viz POSITION_INDEPENDENT_CODE ON)
target_include_directories(drift_viz PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# VTK is public so that the tests can read frames back with its readers.
target_link_libraries(drift_viz
  PUBLIC drift_core ${VTK_LIBRARIES}
  PRIVATE X11::X11 ${DRIFT_CSV_LIBRARY} $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>
          $<BUILD_INTERFACE:drift_warnings>)
target_include_directories(drift_viz SYSTEM PRIVATE ${DRIFT_CSV_INCLUDE_DIR})
target_compile_definitions(drift_viz PUBLIC DRIFT_HAVE_VIZ)
vtk_module_autoinit(TARGETS drift_viz MODULES ${VTK_LIBRARIES})
