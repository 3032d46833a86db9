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

# The served page: build/<preset>/web = web/ + the module + three.js + a model.
if(EXISTS ${PROJECT_SOURCE_DIR}/models/default.safetensors)
  set(MG_WEB_MODEL_DEFAULT ${PROJECT_SOURCE_DIR}/models/default.safetensors)
else()
  set(MG_WEB_MODEL_DEFAULT ${PROJECT_SOURCE_DIR}/models/tiny.safetensors)
endif()
set(MG_WEB_MODEL ${MG_WEB_MODEL_DEFAULT} CACHE FILEPATH "model served by the page")
set(WEB ${CMAKE_BINARY_DIR}/web)
# The page's model picker: 'default' (MG_WEB_MODEL) and every other shipped
# model, listed in models/index.json in this order.
set(MG_WEB_MODEL_IDS default)
set(MG_WEB_MODEL_COPIES COMMAND ${CMAKE_COMMAND} -E copy ${MG_WEB_MODEL} ${WEB}/models/default.safetensors)
foreach(id wide)
  if(EXISTS ${PROJECT_SOURCE_DIR}/models/${id}.safetensors)
    list(APPEND MG_WEB_MODEL_IDS ${id})
    list(APPEND MG_WEB_MODEL_COPIES COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/models/${id}.safetensors ${WEB}/models/)
  endif()
endforeach()
list(JOIN MG_WEB_MODEL_IDS "\", \"" MG_WEB_MODEL_JSON)
file(WRITE ${CMAKE_BINARY_DIR}/models_index.json "[\"${MG_WEB_MODEL_JSON}\"]\n")
set(THREE ${PROJECT_SOURCE_DIR}/node_modules/three)
# app.js is bundled with the parts of three.js it uses and minified (Debian's
# rollup and terser, scripts/deps.sh) into one file; without them the page
# loads three.js whole through its import map.
set(ROLLUP_JS /usr/share/nodejs/rollup/dist/bin/rollup)
set(TERSER_JS /usr/share/nodejs/terser/bin/terser)
if(MG_NODE AND EXISTS ${ROLLUP_JS} AND EXISTS ${TERSER_JS})
  set(APP_STEPS
    COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=/usr/share/nodejs ${MG_NODE} ${ROLLUP_JS} --silent -c ${PROJECT_SOURCE_DIR}/web/bundle.config.mjs
            --environment OUT:${CMAKE_BINARY_DIR}/app.bundle.js
    COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=/usr/share/nodejs ${MG_NODE} ${TERSER_JS} ${CMAKE_BINARY_DIR}/app.bundle.js --module --compress
            --mangle -o ${WEB}/app.js)
  message(STATUS "page: app.js bundled with three.js and minified (rollup, terser)")
else()
  set(APP_STEPS COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/web/app.js ${WEB}/)
  message(STATUS "page: three.js served whole (no rollup/terser: scripts/deps.sh installs them)")
endif()
add_custom_target(web ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${WEB}/models ${WEB}/vendor/addons/controls
  # three.js whole, for the unbundled page's import map (and the tests' own use)
  COMMAND ${CMAKE_COMMAND} -E copy ${THREE}/build/three.module.js ${THREE}/build/three.core.js ${WEB}/vendor/
  COMMAND ${CMAKE_COMMAND} -E copy ${THREE}/examples/jsm/controls/OrbitControls.js ${WEB}/vendor/addons/controls/
  COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/web/index.html ${PROJECT_SOURCE_DIR}/web/style.css ${WEB}/
  ${APP_STEPS}
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:mg_wasm> $<TARGET_FILE_DIR:mg_wasm>/mg_wasm.wasm ${WEB}/
  ${MG_WEB_MODEL_COPIES}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_BINARY_DIR}/models_index.json ${WEB}/models/index.json
  DEPENDS mg_wasm
  COMMENT "Assembling the page in ${WEB}")

if(MG_NODE AND EXISTS /usr/bin/chromium AND EXISTS ${PROJECT_SOURCE_DIR}/node_modules/playwright-core)
  foreach(t page page_ux)
    add_test(NAME browser_${t} COMMAND ${MG_NODE} --test-reporter=tap --test ${PROJECT_SOURCE_DIR}/tests/browser/test_${t}.mjs)
    # 600 s: the two suites run side by side on CI's 2 cores; browser_page took
    # 198 s on an idle machine there and passed 300 s on a loaded one.
    set_tests_properties(browser_${t} PROPERTIES ENVIRONMENT "MG_WEB=${WEB};MG_SRC=${PROJECT_SOURCE_DIR};MG_ARTIFACTS=${CMAKE_BINARY_DIR}/artifacts"
                                                 TIMEOUT 600)
  endforeach()
else()
  message(STATUS "browser tests skipped: need node, /usr/bin/chromium and node_modules (scripts/deps.sh)")
endif()
