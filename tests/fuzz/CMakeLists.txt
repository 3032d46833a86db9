# libFuzzer targets (configure with the `fuzz` preset: clang-14 + libclang-rt-14-dev).
# Each also runs as a short CTest smoke (MG_FUZZ_SECONDS, default 10 s) over its
# committed seed corpus; scripts/fuzz.sh runs longer sessions.
set(MG_FUZZ_SECONDS 10 CACHE STRING "seconds per fuzz target in ctest")
foreach(target bvh safetensors model url style)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${target} PRIVATE mg_core)
  target_compile_definitions(fuzz_${target} PRIVATE MG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # New inputs go to the first (build) folder; the committed seeds stay as they are.
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus_${target})
  add_test(NAME fuzz_${target}
           COMMAND fuzz_${target} -max_total_time=${MG_FUZZ_SECONDS} -max_len=65536 -rss_limit_mb=2048
                   ${CMAKE_CURRENT_BINARY_DIR}/corpus_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(fuzz_${target} PROPERTIES ENVIRONMENT "UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")
endforeach()
