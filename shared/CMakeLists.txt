# The inference core: standard C++ plus header-only nlohmann-json and Eigen.
# No file or network I/O in here.
add_library(mg_core STATIC
  status.cpp
  bvh.cpp
  skeleton.cpp
  curve.cpp
  safetensors.cpp
  model_config.cpp
  model_file.cpp
  gemm.cpp
  generator.cpp
  walk.cpp
  style.cpp
)
target_include_directories(mg_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mg_core PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen)
