# Front-end side of the native tools: file I/O, dataset building, the `mg` CLI,
# and (when LibTorch is found) the trainer.
find_package(CLI11 REQUIRED)

add_library(mg_data STATIC io.cpp progress.cpp dataset.cpp)
target_include_directories(mg_data PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mg_data PUBLIC mg_core)

add_executable(mg mg.cpp)
target_link_libraries(mg PRIVATE mg_data CLI11::CLI11)
