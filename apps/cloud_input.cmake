# Included from apps/CMakeLists.txt: `lscan pose` and the library behind it.
# lscan::pose — pose measurement of a cloud against a CAD model (support-plane crop, unit check,
# global alignment + ICP: pose_measurement.hpp), pose.yaml / truth.yaml I/O (pose_file.hpp, OpenCV
# FileStorage) and cloud file input (cloud_input.hpp, PCL io). VTK is an optional PCL dependency
# we never use; Debian's VTK config fails without MPI, so its lookup is disabled as in
# registration/.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
add_library(lscan_pose STATIC pose_measurement.cpp pose_file.cpp cloud_input.cpp)
add_library(lscan::pose ALIAS lscan_pose)
target_include_directories(lscan_pose PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(lscan_pose SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(lscan_pose PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(lscan_pose PUBLIC lscan::calib lscan::registration
                                 PRIVATE ${PCL_LIBRARIES} opencv_core)
lscan_set_warnings(lscan_pose)

# scan_to_cloud.cpp uses the ProgressBar of cli_common.cpp, so it lives in the executable.
target_sources(lscan PRIVATE cmd_pose.cpp scan_to_cloud.cpp)
target_link_libraries(lscan PRIVATE lscan::pose)
