# apps/experiment: the paper's experiments on the twin. cli_common.cpp provides apps::jsonEscape
# (the lscan executable does the same).
lscan_add_test(test_experiment
  SOURCES pose_experiment_test.cpp paper_experiment_test.cpp
          ${PROJECT_SOURCE_DIR}/apps/cli_common.cpp
  LIBS lscan::experiment)
