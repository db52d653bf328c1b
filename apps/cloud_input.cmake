# Included from apps/CMakeLists.txt: `lscan pose` and the library behind it.
# lscan::pose — pose measurement of a cloud against a CAD model (support-plane crop, unit check,
# global alignment + ICP: pose_measurement.hpp), pose.yaml / truth.yaml I/O (pose_file.hpp, OpenCV
# FileStorage) and cloud file input (cloud_input.hpp: lscan's own PCD and PLY readers; PCL's are
# not safe on untrusted files) and the measured pose's covariance (pose_uncertainty.hpp).
add_library(lscan_pose STATIC pose_measurement.cpp pose_file.cpp cloud_input.cpp
                              pose_uncertainty.cpp)
add_library(lscan::pose ALIAS lscan_pose)
target_include_directories(lscan_pose PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(lscan_pose SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(lscan_pose PUBLIC lscan::calib lscan::registration
                                 PRIVATE lscan::cli_common opencv_core)
lscan_set_warnings(lscan_pose)

# scan_to_cloud.cpp uses the ProgressBar of cli_common.cpp, so it lives in the executable.
target_sources(lscan PRIVATE cmd_pose.cpp scan_to_cloud.cpp)
target_link_libraries(lscan PRIVATE lscan::pose)
