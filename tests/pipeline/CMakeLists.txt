lscan_add_test(test_pipeline
  SOURCES coarse_peak_test.cpp stripe_extractor_test.cpp profile_filter_test.cpp
          pose_interpolation_test.cpp triangulate_profile_test.cpp
  LIBS lscan::pipeline)
