# Runs `mg data cmu-manifest` as scripts/fetch_cmu_styles.sh would, on a
# fixture laid out like the fetched mirror (data/137, data/142) from the CMU
# files the project has (137_04 and five 142 trials), plus a file of an
# unknown skeleton and a broken one; then builds the manifest it writes.
set(fix ${OUT}/cmu_fixture)
file(REMOVE_RECURSE ${fix})
file(MAKE_DIRECTORY ${fix}/data/137 ${fix}/data/142 ${fix}/empty)
file(COPY ${SRC}/data/cmu137-louislar/137_04.bvh DESTINATION ${fix}/data/137)
foreach(t 02 03 08 09 11)
  file(CREATE_LINK ${SRC}/data/cmu142-stylelearning/142_${t}.bvh ${fix}/data/142/142_${t}.bvh SYMBOLIC)
endforeach()
file(WRITE ${fix}/data/142/142_04.bvh "HIERARCHY\nROOT Pelvis\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n JOINT Knee\n {\n  OFFSET 0 -1 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 20\nFrame Time: 0.0083333\n")
foreach(i RANGE 19)
  file(APPEND ${fix}/data/142/142_04.bvh "0 15 ${i} 0 0 0 0 0 0\n")
endforeach()
file(WRITE ${fix}/data/142/142_05.bvh "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0\n")

execute_process(COMMAND ${MG} data cmu-manifest --dir ${fix}/data --trials ${SRC}/data/cmu/WANTED_STYLE_TRIALS.tsv --skeletons ${SRC}/data/skeletons
                        --out ${fix}/manifest.tsv
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mg data cmu-manifest failed (${rc}): ${err}")
endif()
foreach(want "| cat | 137_04 | cmu_motionbuilder | 1938 | 120 |" "| clumsy | 142_03 |" "| marching | 142_11 |"
             "5 of the paper's 28 walking styles in 6 trials (22 not found, 2 refused)"
             "142_04.bvh: no joint map" "142_05.bvh: " "not found (22): 137_08 (Chicken)")
  string(FIND "${out}" "${want}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "mg data cmu-manifest output lacks '${want}':\n${out}")
  endif()
endforeach()
file(STRINGS ${fix}/manifest.tsv rows REGEX "^data/")
list(LENGTH rows n)
if(NOT n EQUAL 12)
  message(FATAL_ERROR "want 6 train and 6 test rows, got ${n}:\n${rows}")
endif()
foreach(want "data/137/137_04.bvh\tcat\tcmu_motionbuilder\ttrain\t1\t1551\tCMU 137_04 Cat"
             "data/137/137_04.bvh\tcat\tcmu_motionbuilder\ttest\t1551\t-\tCMU 137_04 Cat")
  list(FIND rows "${want}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the manifest lacks '${want}':\n${rows}")
  endif()
endforeach()
execute_process(COMMAND ${MG} data build --manifest ${fix}/manifest.tsv --skeletons ${SRC}/data/skeletons --out ${fix}/cmu.safetensors
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "\\| marching +\\| +1 \\| +1 \\|" OR NOT out MATCHES "12 clips")
  message(FATAL_ERROR "mg data build of the CMU manifest (${rc}): ${out} ${err}")
endif()
# Nothing usable, and a trials file that is not one: clear errors.
execute_process(COMMAND ${MG} data cmu-manifest --dir ${fix}/empty --trials ${SRC}/data/cmu/WANTED_STYLE_TRIALS.tsv --skeletons ${SRC}/data/skeletons
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "none of the paper's 30 walking trials")
  message(FATAL_ERROR "an empty folder must fail with a message (${rc}): ${err}")
endif()
execute_process(COMMAND ${MG} data cmu-manifest --dir ${fix}/data --trials ${SRC}/data/manifest.tsv --skeletons ${SRC}/data/skeletons
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "header must start subject")
  message(FATAL_ERROR "a manifest given as the trials file must fail with a message (${rc}): ${err}")
endif()
# One manifest across skeletons (Bandai and CMU joint maps): every clip is
# retargeted onto one body, and the table says where each style came from.
file(WRITE ${fix}/mixed.tsv "file\tstyle\tskeleton\tsplit\tfirst\tlast\tsource_style\n"
  "${SRC}/data/bandai-namco-2/dataset-2_walk_normal_001.bvh\tnormal\tbandai\ttrain\t-\t-\tnormal\n"
  "${SRC}/data/bandai-namco-2/dataset-2_walk_elderly_001.bvh\told\tbandai\ttrain\t-\t-\telderly\n"
  "data/137/137_04.bvh\tcat\tcmu_motionbuilder\ttrain\t1\t-\tCat\n"
  "data/142/142_08.bvh\thappy\tcmu_motionbuilder\ttest\t1\t-\tHappy\n")
execute_process(COMMAND ${MG} data build --manifest ${fix}/mixed.tsv --skeletons ${SRC}/data/skeletons --out ${fix}/mixed.safetensors
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
foreach(want "every clip retargeted onto the median bone lengths" "| old | bandai-namco-2 | elderly | 1 |" "| cat | 137 | Cat | 1 |" "4 clips")
  string(FIND "${out}" "${want}" at)
  if(NOT rc EQUAL 0 OR at EQUAL -1)
    message(FATAL_ERROR "mg data build of a mixed manifest (${rc}) lacks '${want}':\n${out}${err}")
  endif()
endforeach()
