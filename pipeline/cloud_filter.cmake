# Included from pipeline/CMakeLists.txt: the cloud-level filters (cloud_filter.cpp) search FLANN's
# kd-tree, the one pcl::KdTreeFLANN builds (header-only templates; FLANN's index serialisation
# pulls in LZ4). FLANN only in that .cpp.
find_path(LSCAN_FLANN_INCLUDE_DIR flann/algorithms/kdtree_single_index.h REQUIRED)
find_library(LSCAN_LZ4_LIBRARY lz4 REQUIRED)
target_sources(lscan_pipeline PRIVATE cloud_filter.cpp)
target_include_directories(lscan_pipeline SYSTEM PRIVATE ${LSCAN_FLANN_INCLUDE_DIR})
target_link_libraries(lscan_pipeline PRIVATE ${LSCAN_LZ4_LIBRARY})
