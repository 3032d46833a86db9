find_package(Catch2 2 REQUIRED)
include(Catch)

add_executable(mg_tests
  test_main.cpp
  test_bvh.cpp
  test_skeleton.cpp
  test_curve.cpp
  test_safetensors.cpp
  test_dataset.cpp
  test_generator.cpp
  test_walk.cpp
  test_gait.cpp
  test_style.cpp
  test_model_file.cpp
  test_shipped_model.cpp
  test_io.cpp
)
target_link_libraries(mg_tests PRIVATE mg_data Catch2::Catch2)
target_compile_definitions(mg_tests PRIVATE MG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(mg_tests WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

if(TARGET mg_train)
  add_executable(mg_trainer_tests test_main.cpp test_trainer.cpp)
  target_link_libraries(mg_trainer_tests PRIVATE mg_train Catch2::Catch2)
  target_compile_definitions(mg_trainer_tests PRIVATE MG_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MG_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}" MG_BIN="$<TARGET_FILE:mg>")
  add_dependencies(mg_trainer_tests mg)
  target_compile_options(mg_trainer_tests PRIVATE -Wno-unused-parameter)
  catch_discover_tests(mg_trainer_tests WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTIES ENVIRONMENT "OPENBLAS_NUM_THREADS=1")
  add_test(NAME cli_eval_smoke
    COMMAND ${CMAKE_COMMAND} -DMG=$<TARGET_FILE:mg> -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_eval.cmake)
  set_tests_properties(cli_eval_smoke PROPERTIES ENVIRONMENT "OPENBLAS_NUM_THREADS=1" TIMEOUT 300)
  # A table of hostile arguments and files (issue 14), each under a time and an address-space limit.
  add_test(NAME cli_hostile COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_hostile.sh $<TARGET_FILE:mg> ${PROJECT_SOURCE_DIR}
                                    ${CMAKE_CURRENT_BINARY_DIR}/cli_hostile)
  set_tests_properties(cli_hostile PROPERTIES ENVIRONMENT "OPENBLAS_NUM_THREADS=1" TIMEOUT 900)
endif()

add_test(NAME cli_data_build
  COMMAND ${CMAKE_COMMAND} -DMG=$<TARGET_FILE:mg> -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_data_build.cmake)
add_test(NAME cli_cmu_manifest
  COMMAND ${CMAKE_COMMAND} -DMG=$<TARGET_FILE:mg> -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_cmu_manifest.cmake)
