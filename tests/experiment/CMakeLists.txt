# apps/experiment: the paper's experiments on the twin.
lscan_add_test(test_experiment
  SOURCES pose_experiment_test.cpp paper_experiment_test.cpp scene_experiment_test.cpp
          pose_coverage_test.cpp
  LIBS lscan::experiment)
