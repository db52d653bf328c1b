# lscan::registration — the target's CAD model (mesh I/O, sampling) and its registration to a scan
# (ICP, global alignment): the pose measurement of paper IV-D. Independent of lscan::calib.
# Public headers use Eigen and std only; PCL and TBB stay private.
# VTK is only an optional PCL dependency (2d, io) that we never use; Debian's VTK config also
# fails without MPI::MPI_C. Disable its lookup in this directory. No "io": our loaders are our own.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
# kdtree: the model's neighbour graph; features + search: scan normals for global alignment.
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search features)

add_library(lscan_registration)
add_library(lscan::registration ALIAS lscan_registration)
target_sources(lscan_registration PRIVATE
  mesh.cpp
  mesh_io.cpp
  model_sampling.cpp
  registration_model.cpp
  icp.cpp
  global_alignment.cpp
  pose_covariance.cpp
  view_coverage.cpp
  model_symmetry.cpp
  relative_pose.cpp
)
target_include_directories(lscan_registration PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(lscan_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(lscan_registration PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(lscan_registration
  PUBLIC Eigen3::Eigen lscan::errors
  PRIVATE ${PCL_LIBRARIES} TBB::tbb)
lscan_set_warnings(lscan_registration)

# lscan::pcl_icp_reference — PCL's ICP behind a plain interface (pcl_icp_reference.hpp): the
# independent implementation the cross-check test and the registration benchmark compare with.
# Built only when one of them is (EXCLUDE_FROM_ALL).
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search registration)
add_library(lscan_pcl_icp_reference STATIC EXCLUDE_FROM_ALL pcl_icp_reference.cpp)
add_library(lscan::pcl_icp_reference ALIAS lscan_pcl_icp_reference)
target_include_directories(lscan_pcl_icp_reference PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(lscan_pcl_icp_reference SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(lscan_pcl_icp_reference PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(lscan_pcl_icp_reference PUBLIC Eigen3::Eigen PRIVATE ${PCL_LIBRARIES})
# GCC 12 reports false -Warray-bounds positives inside Eigen's SSE loads instantiated by PCL's
# registration templates (float Matrix<3,1>); not our code.
target_compile_options(lscan_pcl_icp_reference PRIVATE -Wno-array-bounds)
lscan_set_warnings(lscan_pcl_icp_reference)
