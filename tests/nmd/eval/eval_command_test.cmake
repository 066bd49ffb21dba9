# Checks `nmd eval` from outside: run with -DNMD=<nmd binary> -DREPO=<checkout>
# -DDATA=<data folder> -DOUT=<scratch folder> -P eval_command_test.cmake.
# The shipped model and classifiers on 6 pairs, 1 trial: the report files and
# figures exist, the calibration rows come out as they must (output = content
# clip has the real-mocap CRA, output = style clip its SRA, the content clip
# never has the style clip's style), and bad usage exits 2, a missing file 1.
file(REMOVE_RECURSE ${OUT})
if(NOT EXISTS ${REPO}/data/bandai-namco-2/.extracted)  # a fresh clone: extract set 2 first
  execute_process(COMMAND ${CMAKE_COMMAND} -E env NMD_DATA=${DATA} ${REPO}/tools/extract-data.sh
                  RESULT_VARIABLE code OUTPUT_QUIET)
  if(NOT code EQUAL 0)
    message(FATAL_ERROR "tools/extract-data.sh failed (${code})")
  endif()
endif()
set(model ${REPO}/docs/models/nmd-bandai2.safetensors)
set(classifiers ${REPO}/docs/models/classifiers-bandai2.safetensors)
function(run expect_code)
  execute_process(COMMAND ${NMD} eval ${ARGN} RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT code EQUAL expect_code)
    message(FATAL_ERROR "nmd eval ${ARGN}: exit ${code}, expected ${expect_code}\n${out}${err}")
  endif()
endfunction()

run(0 --model shipped=${model} --classifiers ${classifiers} --data ${DATA} --pairs 6 --trials 1
    --seed 3 --filmstrip-pairs 1 --no-progress --out ${OUT})
foreach(f report.md report.json shipped-content-pca.png shipped-style-pca.png shipped-filmstrip.png
        shipped-pairs/index.html shipped-pairs/1)
  if(NOT EXISTS ${OUT}/${f})
    message(FATAL_ERROR "nmd eval did not write ${f}")
  endif()
endforeach()

file(READ ${OUT}/report.json json)
string(JSON rows LENGTH ${json} rows)
if(NOT rows EQUAL 6)
  message(FATAL_ERROR "report.json has ${rows} rows, expected 6 (5 calibration rows and the model)")
endif()
function(metric out row name)
  string(JSON v GET ${json} rows ${row} ${name} mean)
  set(${out} ${v} PARENT_SCOPE)
endfunction()
string(JSON name0 GET ${json} rows 0 name)
string(JSON name5 GET ${json} rows 5 name)
if(NOT name0 STREQUAL "real mocap" OR NOT name5 STREQUAL "shipped")
  message(FATAL_ERROR "rows 0 and 5 are '${name0}' and '${name5}'")
endif()
metric(real_cra 0 cra)
metric(real_sra 0 sra)
metric(content_cra 1 cra)
metric(content_sra 1 sra)
metric(style_sra 2 sra)
if(NOT real_cra STREQUAL content_cra OR NOT real_sra STREQUAL style_sra)
  message(FATAL_ERROR "calibration: real mocap ${real_cra}/${real_sra}, output = content clip CRA "
                      "${content_cra}, output = style clip SRA ${style_sra}")
endif()
if(NOT content_sra EQUAL 0)
  message(FATAL_ERROR "the content clip was given the style clip's style (SRA ${content_sra}); "
                      "pairs must have different styles and the classifiers must be right")
endif()
string(JSON pairs GET ${json} pairs_per_trial)
string(JSON hash GET ${json} files 1 sha256)
file(SHA256 ${model} want)
if(NOT pairs EQUAL 6 OR NOT hash STREQUAL want)
  message(FATAL_ERROR "report.json: ${pairs} pairs, model sha256 ${hash} (file: ${want})")
endif()

run(2 --model ${model} --out ${OUT}/x)  # no --classifiers
run(2 --classifiers ${classifiers} --out ${OUT}/x --pairs 0)
run(1 --model ${OUT}/missing.safetensors --classifiers ${classifiers} --data ${DATA} --out ${OUT}/x
    --pairs 2 --trials 1)
