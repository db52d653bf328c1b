# Included from pipeline/CMakeLists.txt: the cloud-level filters (cloud_filter.cpp) use PCL's
# outlier removals. PCL only in that .cpp; no VTK (see registration/CMakeLists.txt).
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search filters)
target_sources(lscan_pipeline PRIVATE cloud_filter.cpp)
target_include_directories(lscan_pipeline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
set_source_files_properties(cloud_filter.cpp PROPERTIES COMPILE_DEFINITIONS "${PCL_DEFINITIONS}")
target_link_libraries(lscan_pipeline PRIVATE ${PCL_LIBRARIES})
