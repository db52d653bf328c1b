lscan_add_test(test_verification
  SOURCES verification_test.cpp
  LIBS lscan::pipeline)
