lscan_add_test(test_sim
  SOURCES scenario_test.cpp ur5_kinematics_test.cpp procedure_test.cpp board_render_test.cpp
          stripe_render_test.cpp dataset_test.cpp
  LIBS lscan::sim lscan::calib ${OpenCV_LIBS})
target_include_directories(test_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
