# The one binary, build/bin/lscan, with one source file per subcommand.
add_executable(lscan
  main.cpp
  cli_common.cpp
  cmd_info.cpp
  cmd_poses.cpp
  cmd_simulate.cpp
  cmd_calibrate.cpp
  cmd_scan.cpp
  cmd_compare.cpp
  cmd_verify.cpp
)
target_link_libraries(lscan PRIVATE lscan::calib lscan::pipeline lscan::registration lscan::sim
                                    lscan::version CLI11::CLI11)
lscan_set_warnings(lscan)
