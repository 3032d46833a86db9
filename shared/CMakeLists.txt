# The inference core: standard C++ plus header-only nlohmann-json and Eigen.
# No file or network I/O in here.
add_library(mg_core STATIC
  status.cpp
  bvh.cpp
  number_text.cpp
  skeleton.cpp
  curve.cpp
  gait.cpp
  safetensors.cpp
  model_config.cpp
  model_file.cpp
  gemm.cpp
  parallel.cpp
  winograd.cpp
  generator.cpp
  walk.cpp
  walk_cleanup.cpp
  walk_legs.cpp
  walk_take.cpp
  style.cpp
)
target_include_directories(mg_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mg_core PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen)
if(NOT EMSCRIPTEN)  # the portable GEMM splits big layers over threads natively
  find_package(Threads REQUIRED)
  target_link_libraries(mg_core PUBLIC Threads::Threads)
endif()

# XNNPACK backend (native only): Debian's libxnnpack-dev has no CMake or
# pkg-config file, so look for the header and libraries directly.
if(MG_WITH_XNNPACK AND NOT EMSCRIPTEN)
  find_path(XNNPACK_INCLUDE_DIR xnnpack.h)
  find_library(XNNPACK_LIBRARY XNNPACK)
  find_library(PTHREADPOOL_LIBRARY pthreadpool)
  find_library(CPUINFO_LIBRARY cpuinfo)
  if(XNNPACK_INCLUDE_DIR AND XNNPACK_LIBRARY AND PTHREADPOOL_LIBRARY)
    message(STATUS "XNNPACK found: building the xnnpack backend")
    target_compile_definitions(mg_core PUBLIC MG_HAVE_XNNPACK=1)
    target_include_directories(mg_core PRIVATE ${XNNPACK_INCLUDE_DIR})
    target_link_libraries(mg_core PUBLIC ${XNNPACK_LIBRARY} ${PTHREADPOOL_LIBRARY})
    if(CPUINFO_LIBRARY)
      target_link_libraries(mg_core PUBLIC ${CPUINFO_LIBRARY})
    endif()
  else()
    message(STATUS "XNNPACK not found: only the portable backend is built")
  endif()
endif()

# GCC 12 warns (maybe-uninitialized) inside Eigen's AVX-512 packet code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(gemm.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized")
endif()
