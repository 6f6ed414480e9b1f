# sim: the plant (ball, paddle, arm, cameras). Depends on Eigen, OpenCV and fmt; not on csp.
# Debian splits OpenCV into per-module packages without a CMake config; find the two
# modules used directly (not imgcodecs: the figure is written with libpng, tools/).
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc)
  find_library(OPENCV_${module}_LIBRARY opencv_${module} REQUIRED)
endforeach()

add_library(sim
  params.cpp
  kinematics.cpp
  dynamics.cpp
  plant.cpp
  camera.cpp
  calibration.cpp)
target_include_directories(sim PUBLIC ${PROJECT_SOURCE_DIR})
# SYSTEM: OpenCV 4.6's headers are not warning-clean in C++20.
target_include_directories(sim SYSTEM PUBLIC ${OPENCV_INCLUDE_DIR})
target_link_libraries(sim PUBLIC Eigen3::Eigen fmt::fmt
  ${OPENCV_core_LIBRARY} ${OPENCV_imgproc_LIBRARY})
# The camera's per-pixel loops (noise, threshold, moments) are written for the
# vectoriser; GCC's -O2 "very cheap" cost model leaves them scalar (GCC only: clang's
# -O2 vectoriser already weighs costs, and it refuses the flag).
set_source_files_properties(camera.cpp PROPERTIES COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU>:-fvect-cost-model=dynamic>")
