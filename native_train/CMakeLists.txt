# Front-end side of the native tools: file I/O, dataset building, the `mg` CLI,
# and (when LibTorch is found) the trainer.
find_package(CLI11 REQUIRED)

add_library(mg_data STATIC io.cpp progress.cpp dataset.cpp cmu_manifest.cpp gait_eval.cpp)
target_include_directories(mg_data PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mg_data PUBLIC mg_core)

# `mg` links only the core: generate, data, bench of the core's backends and
# --help start in milliseconds. With LibTorch, `mg-torch` (the same CLI, plus
# train, export, eval and the LibTorch baseline) is built beside it and `mg`
# runs it for those commands.
add_executable(mg mg.cpp bench.cpp)
target_link_libraries(mg PRIVATE mg_data CLI11::CLI11)

# The trainer needs LibTorch (Debian's libtorch-dev); without it `mg` still
# builds with data, generate and bench, and says how to get training.
if(Torch_FOUND)
  message(STATUS "LibTorch found: building the trainer")
  add_library(mg_train STATIC model.cpp train.cpp plot.cpp export.cpp distributed.cpp eval.cpp)
  target_include_directories(mg_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(mg_train PUBLIC mg_data ${TORCH_LIBRARIES} ${CMAKE_DL_LIBS})
  # GCC 12 reports maybe-uninitialized inside LibTorch's headers; not ours.
  target_compile_options(mg_train PUBLIC -Wno-unused-parameter -Wno-maybe-uninitialized)
  add_executable(mg-torch mg.cpp bench.cpp)
  target_link_libraries(mg-torch PRIVATE mg_train CLI11::CLI11)
  target_compile_definitions(mg-torch PRIVATE MG_HAVE_TORCH=1)
  target_compile_definitions(mg PRIVATE MG_TORCH_TOOL="mg-torch")
  add_dependencies(mg mg-torch)  # built together: `mg train` runs it
else()
  message(STATUS "LibTorch not found (or MG_WITH_TORCH=OFF): the trainer is skipped; install libtorch-dev (scripts/deps.sh) to train")
endif()

# GCC 12 warns (maybe-/uninitialized) inside Eigen's AVX-512 code used by eval.cpp.
if(TARGET mg_train AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(eval.cpp PROPERTIES COMPILE_OPTIONS "-Wno-uninitialized;-Wno-maybe-uninitialized")
endif()
