# CI smoke run of `mg eval` on the tiny test model: every section is written
# and every number is finite.
execute_process(COMMAND ${MG} data build --manifest ${SRC}/data/manifest.tsv --out ${OUT}/eval_data.safetensors
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mg data build failed: ${err}")
endif()
# mg data gait: the takes' spreads printed, and written into a copy of a
# weight file whose network is untouched (seed 0, the mean take, walks the
# same at one speed: tiny has no gait, so the copy gains natural speeds too;
# seed 1 leans and swings as a take of old does).
execute_process(COMMAND ${MG} data gait --data ${OUT}/eval_data.safetensors --model ${SRC}/models/tiny.safetensors --out ${OUT}/tiny_gait.safetensors
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "lean sd" OR NOT out MATCHES "\nold +[0-9.]+ +[0-9.]+ +[0-9.]+ +[1-9]")
  message(FATAL_ERROR "mg data gait (${rc}): ${out}${err}")
endif()
foreach(seed 0 1)
  foreach(model tiny tiny_gait)
    set(file ${SRC}/models/tiny.safetensors)
    if(model STREQUAL "tiny_gait")
      set(file ${OUT}/tiny_gait.safetensors)
    endif()
    execute_process(COMMAND ${MG} generate --model ${file} --style old --path "0,0;6,0" --speed 1.2 --seed ${seed} --out ${OUT}/gait_${model}_${seed}.json
                    RESULT_VARIABLE rc ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "mg generate with ${model} failed: ${err}")
    endif()
  endforeach()
endforeach()
file(SHA256 ${OUT}/gait_tiny_0.json a0)
file(SHA256 ${OUT}/gait_tiny_gait_0.json b0)
file(SHA256 ${OUT}/gait_tiny_1.json a1)
file(SHA256 ${OUT}/gait_tiny_gait_1.json b1)
if(NOT a0 STREQUAL b0 OR a1 STREQUAL b1)
  message(FATAL_ERROR "mg data gait must keep the network (seed 0 the same) and add the take (seed 1 differs)")
endif()
execute_process(COMMAND ${MG} data gait --data ${OUT}/eval_data.safetensors --model ${OUT}/no_such.safetensors --out ${OUT}/x.safetensors
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "cannot open")
  message(FATAL_ERROR "mg data gait with a missing model must fail with a message: ${err}")
endif()
execute_process(COMMAND ${MG} eval --model ${SRC}/models/tiny.safetensors --data ${OUT}/eval_data.safetensors --out ${OUT}/eval --quick
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mg eval failed (${rc}): ${err}")
endif()
file(READ ${OUT}/eval/README.md report)
foreach(want "## Definitions" "## Walks on drawn paths" "walks that pass" "cadence within 25 %" "median contact toe speed"
             "Style accuracy of the independent classifier on the drawn-path walks" "### Straight line" "### Seeds that differ like takes"
             "### Real clips, per style" "## Headline" "style accuracy" "trajectory error" "bone error" "speed-gated skate" "Frechet distance"
             "diversity over seeds" "## Per style" "## Confusion matrix" "## Style map" "## Interpolation" "## Arithmetic"
             "## Layer mixing" "| split (fine levels) |")
  string(FIND "${report}" "${want}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the eval report lacks '${want}'")
  endif()
endforeach()
string(TOLOWER "${report}" lower)
if(lower MATCHES "[^a-z](nan|inf)[^a-z]")
  message(FATAL_ERROR "the eval report has a non-finite number:\n${report}")
endif()
foreach(png pca.png confusion.png cadence_speed.png filmstrips.png layer_mix.png)
  if(NOT EXISTS ${OUT}/eval/${png})
    message(FATAL_ERROR "mg eval wrote no ${png}")
  endif()
endforeach()
