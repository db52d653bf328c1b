# config/pipeline.yaml and config/registration.yaml: defaults, round trips, every bad value.
lscan_add_test(test_config
  SOURCES config_test.cpp
  LIBS lscan::app_config)
