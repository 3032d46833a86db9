# The WebAssembly module of the core (portable SIMD128 backend), as an ES module.
add_executable(mg_wasm mg_wasm.cpp)
target_link_libraries(mg_wasm PRIVATE mg_core)
set_target_properties(mg_wasm PROPERTIES SUFFIX ".mjs")
target_link_options(mg_wasm PRIVATE --bind -sMODULARIZE=1 -sEXPORT_ES6=1 -sEXPORT_NAME=createMg -sALLOW_MEMORY_GROWTH=1
                    -sENVIRONMENT=web,worker,node -sFILESYSTEM=0 -O3)

# Node tests of the module through CTest.
find_program(MG_NODE node)
if(MG_NODE)
  enable_testing()
  add_test(NAME wasm_node COMMAND ${MG_NODE} --no-experimental-fetch ${PROJECT_SOURCE_DIR}/tests/wasm/test_wasm.mjs
                                  $<TARGET_FILE:mg_wasm> ${PROJECT_SOURCE_DIR})
endif()
