# CI smoke run of `mg eval` on the tiny test model: every section is written
# and every number is finite.
execute_process(COMMAND ${MG} data build --manifest ${SRC}/data/manifest.tsv --out ${OUT}/eval_data.safetensors
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mg data build failed: ${err}")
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
