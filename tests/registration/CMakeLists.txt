lscan_add_test(test_registration
  SOURCES mesh_io_test.cpp model_sampling_test.cpp registration_model_test.cpp icp_test.cpp
          global_alignment_test.cpp relative_pose_test.cpp global_alignment_random_test.cpp
  LIBS lscan::registration)

# Cross-check against PCL's ICP: PCL only here, in its own executable (its ICP is header-only and
# slow to compile), so the core tests stay light.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search registration)
lscan_add_test(test_registration_pcl
  SOURCES icp_pcl_compare_test.cpp
  LIBS lscan::registration ${PCL_LIBRARIES})
target_include_directories(test_registration_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(test_registration_pcl PRIVATE ${PCL_DEFINITIONS})
# GCC 12 reports false -Warray-bounds positives inside Eigen's SSE loads instantiated by PCL's
# registration templates (float Matrix<3,1>); not our code.
target_compile_options(test_registration_pcl PRIVATE -Wno-array-bounds)
