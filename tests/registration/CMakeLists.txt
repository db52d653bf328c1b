lscan_add_test(test_registration
  SOURCES mesh_io_test.cpp model_sampling_test.cpp registration_model_test.cpp icp_test.cpp
          global_alignment_test.cpp relative_pose_test.cpp global_alignment_random_test.cpp
          model_symmetry_test.cpp
  LIBS lscan::registration)

# Cross-check against PCL's ICP (registration/pcl_icp_reference.hpp: PCL's templates compiled once,
# shared with bench/registration_bench), in its own executable so the core tests stay light.
lscan_add_test(test_registration_pcl
  SOURCES icp_pcl_compare_test.cpp
  LIBS lscan::registration lscan::pcl_icp_reference)
