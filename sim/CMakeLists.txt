# lscan::sim — the digital twin of the paper's rig: scenario, UR5 kinematics, image rendering
# through the sensor model, and the dataset generators (docs/twin.md). It uses calib's camera
# model and file writers, never its extractor or solvers. OpenCV, TBB and yaml-cpp stay private.
add_library(lscan_sim)
add_library(lscan::sim ALIAS lscan_sim)
target_sources(lscan_sim PRIVATE
  scenario.cpp
  ur5_kinematics.cpp
  image_renderer.cpp
  procedure.cpp
  dataset_generator.cpp
  prism_model.cpp
  stl_io.cpp
  scan_generator.cpp
  part_models.cpp
  scan_scene.cpp
  robot_stream_error.cpp
)
target_include_directories(lscan_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_sim
  PUBLIC Eigen3::Eigen lscan::calib
  PRIVATE ${OpenCV_LIBS} TBB::tbb yaml-cpp)
target_include_directories(lscan_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
lscan_set_warnings(lscan_sim)
target_sources(lscan_sim PRIVATE live_cell.cpp)  # the twin as a production cell (lscan run)
target_sources(lscan_sim PRIVATE rtde_server.cpp)  # a UR controller's RTDE on loopback (sim/rtde_server.hpp)
target_sources(lscan_sim PRIVATE line_stream_server.cpp)  # the robot line stream on loopback
# lscan::sim_camera — the twin's camera as a GigE Vision device (Aravis' in-process fake camera,
# sim/fake_camera.hpp): `lscan simulate cell --serve`. Aravis and GLib stay private to it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
add_library(lscan_sim_camera STATIC fake_camera.cpp)
add_library(lscan::sim_camera ALIAS lscan_sim_camera)
target_include_directories(lscan_sim_camera PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_sim_camera PUBLIC lscan::sim PRIVATE PkgConfig::ARAVIS)
lscan_set_warnings(lscan_sim_camera)
