# Checks `nmd eval` from outside: run with -DNMD=<nmd binary> -DREPO=<checkout>
# -DDATA=<data folder> -DOUT=<scratch folder> -P eval_command_test.cmake.
# The shipped model and classifiers on 6 pairs, 1 trial of the default
# (validation) split, at strengths 0.5 and 1: the report files and figures
# exist, the calibration rows come out as they must (output = content clip has
# the real-mocap CRA, output = style clip its SRA, the content clip never has
# the style clip's style but always its own, the mocap's own heading error is
# 0), the model has a row per strength and the self-reconstruction row
# (strength 0) after them, every row with motions has its decisive-feature
# checks, the model's codes have their linear probes, pairs.csv has its header and one line per pair and row,
# the file with the position judge adds CRA-2 / CRA both (and the old one does not), --split test
# reads the test takes, --calibrate-checks writes its table, and bad usage
# exits 2, a missing file 1.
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
    --seed 3 --filmstrip-pairs 1 --no-progress --strengths 0.5,1 --out ${OUT})
foreach(f report.md report.json shipped-content-pca.png shipped-style-pca.png shipped-filmstrip.png
        shipped-pairs/index.html shipped-pairs/1)
  if(NOT EXISTS ${OUT}/${f})
    message(FATAL_ERROR "nmd eval did not write ${f}")
  endif()
endforeach()

file(READ ${OUT}/report.json json)
string(JSON rows LENGTH ${json} rows)
if(NOT rows EQUAL 8)
  message(FATAL_ERROR "report.json has ${rows} rows, expected 8 (5 calibration rows and the "
                      "model at 0.5, 1 and 0)")
endif()
function(metric out row name)
  string(JSON v GET ${json} rows ${row} ${name} mean)
  set(${out} ${v} PARENT_SCOPE)
endfunction()
string(JSON name0 GET ${json} rows 0 name)
string(JSON name5 GET ${json} rows 5 name)
string(JSON name6 GET ${json} rows 6 name)
string(JSON name7 GET ${json} rows 7 name)
if(NOT name0 STREQUAL "real mocap" OR NOT name5 STREQUAL "shipped strength 0.5"
   OR NOT name6 STREQUAL "shipped" OR NOT name7 STREQUAL "shipped self-reconstruction")
  message(FATAL_ERROR "rows 0, 5, 6 and 7 are '${name0}', '${name5}', '${name6}' and '${name7}'")
endif()
foreach(row 5 6 7)
  string(JSON strength GET ${json} rows ${row} strength)
  list(APPEND strengths ${strength})
endforeach()
if(NOT strengths STREQUAL "0.5;1;0")
  message(FATAL_ERROR "the model rows' strengths are ${strengths}, expected 0.5, 1 and 0")
endif()
# Every row with motions has its checks, on every pair (set 2: every content has one).
foreach(row 0 1 2 3 4 5 6 7)
  string(JSON checked GET ${json} rows ${row} checks pairs)
  if(NOT checked EQUAL 6)
    message(FATAL_ERROR "row ${row}: decisive-feature checks on ${checked} pairs, expected 6")
  endif()
endforeach()
# The linear probes of the model's codes: four, trained on the training
# takes; the style code's own label is read far above its chance.
string(JSON probes LENGTH ${json} probes shipped)
string(JSON probe2 GET ${json} probes shipped 2 probe)
string(JSON probe2_acc GET ${json} probes shipped 2 accuracy)
string(JSON probe2_chance GET ${json} probes shipped 2 chance)
if(NOT probes EQUAL 4 OR NOT probe2 STREQUAL "style from z_s" OR probe2_acc LESS 0.6
   OR probe2_chance GREATER 0.4)
  message(FATAL_ERROR "probes: ${probes}, the third '${probe2}' at ${probe2_acc} (chance "
                      "${probe2_chance})")
endif()
string(JSON own GET ${json} rows 1 own_style mean)
if(NOT own EQUAL 1)
  message(FATAL_ERROR "output = content clip: own style ${own}, expected 1 (the classifier is "
                      "right on every validation take)")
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
string(JSON split GET ${json} split)
if(NOT split STREQUAL "validation")
  message(FATAL_ERROR "report.json: split '${split}', expected the default, validation")
endif()
# The grounding metrics: the mocap against itself faces the same way, and its
# own planted feet move a little (about 5 cm/s on set 2), below the 15 cm/s
# threshold that defines planted.
string(JSON heading GET ${json} rows 1 grounding mean heading_error)
string(JSON skate GET ${json} rows 0 grounding mean skate_planted)
if(NOT heading EQUAL 0 OR skate LESS 0.5 OR skate GREATER 15)
  message(FATAL_ERROR "output = content clip: heading error ${heading}, skate ${skate} cm/s")
endif()
file(STRINGS ${OUT}/pairs.csv csv)
list(LENGTH csv lines)
list(GET csv 0 header)
set(want_header "row,trial,pair,content_clip,style_clip,content_label,style_label,predicted_content,predicted_style,predicted_style_dyn,skate_planted,skate_floor,height_planted,heading_error,pelvis_turn_error,lean_side,lean_forward,sway_side,sway_forward,pace_content,pace_style,check_wave,check_raise,check_hands,check_turn,check_straight,check_flight,checks_all")
if(NOT header STREQUAL want_header)
  message(FATAL_ERROR "pairs.csv header:\n${header}\nexpected\n${want_header}")
endif()
if(NOT lines EQUAL 49)
  message(FATAL_ERROR "pairs.csv has ${lines} lines, expected 49 (the header, 8 rows x 6 pairs)")
endif()
list(GET csv 48 last)
if(NOT last MATCHES "^shipped self-reconstruction,1,6,")
  message(FATAL_ERROR "pairs.csv's last line is not the self-reconstruction's 6th pair: ${last}")
endif()
string(JSON pairs GET ${json} pairs_per_trial)
string(JSON hash GET ${json} files 1 sha256)
file(SHA256 ${model} want)
if(NOT pairs EQUAL 6 OR NOT hash STREQUAL want)
  message(FATAL_ERROR "report.json: ${pairs} pairs, model sha256 ${hash} (file: ${want})")
endif()

# The old file has no position judge: no CRA-2 column, and a remark says so.
file(READ ${OUT}/report.md md)
if(md MATCHES "\\| CRA-2 \\|" OR NOT md MATCHES "no second content judge")
  message(FATAL_ERROR "report.md with the three-net file: a CRA-2 column, or no remark")
endif()
# The file with the second content judge (docs/evaluation.md): CRA-2 and CRA
# both in every format, the real mocap's CRA-2 high, the first judge's CRA the
# same as with the old file (the same nets).
string(JSON old_cra GET ${json} rows 0 cra mean)
run(0 --model shipped=${model} --classifiers ${REPO}/docs/models/classifiers-bandai2-v2.safetensors
    --data ${DATA} --pairs 6 --trials 1 --seed 3 --no-probes --no-figures --no-progress
    --out ${OUT}/v2)
file(READ ${OUT}/v2/report.json json2)
string(JSON v2_cra GET ${json2} rows 0 cra mean)
string(JSON v2_cra_pos GET ${json2} rows 0 cra_pos mean)
string(JSON model_cra_both GET ${json2} rows 5 cra_both mean)  # fails when missing
if(NOT v2_cra EQUAL old_cra OR v2_cra_pos LESS 0.8)
  message(FATAL_ERROR "v2 file: real mocap CRA ${v2_cra} (old file ${old_cra}), CRA-2 ${v2_cra_pos}")
endif()
file(READ ${OUT}/v2/report.md md2)
if(NOT md2 MATCHES "\\| row \\| CRA \\| CRA-2 \\| CRA both \\|")
  message(FATAL_ERROR "v2 report.md has no CRA-2 / CRA both columns")
endif()
file(STRINGS ${OUT}/v2/pairs.csv csv2 LIMIT_COUNT 1)
if(NOT csv2 MATCHES ",checks_all,predicted_content_pos$")
  message(FATAL_ERROR "v2 pairs.csv header: ${csv2}")
endif()

# The test split, once, without a model: the calibration rows on the test takes.
# --calibrate-checks: the checks' figures on the training takes.
run(0 --calibrate-checks --data ${DATA} --no-progress --out ${OUT}/calibration)
file(READ ${OUT}/calibration/check-calibration.md calibration)
if(NOT calibration MATCHES "original training takes of bandai2"
   OR NOT calibration MATCHES "\\| walk-turn-left \\|")
  message(FATAL_ERROR "check-calibration.md:\n${calibration}")
endif()
run(0 --classifiers ${classifiers} --data ${DATA} --split test --pairs 3 --trials 1 --no-progress
    --out ${OUT}/test)
file(READ ${OUT}/test/report.json json)
string(JSON split GET ${json} split)
if(NOT split STREQUAL "test")
  message(FATAL_ERROR "--split test: report.json says '${split}'")
endif()

run(2 --model ${model} --out ${OUT}/x)  # no --classifiers
run(2 --classifiers ${classifiers} --out ${OUT}/x --split train)
run(2 --classifiers ${classifiers} --out ${OUT}/x --pairs 0)
run(2 --classifiers ${classifiers} --out ${OUT}/x --strengths 0.5,2)
run(2 --classifiers ${classifiers} --out ${OUT}/x --strengths 0.5,x)
run(2 --classifiers ${classifiers} --out ${OUT}/x --strengths 1,1)
run(2 --classifiers ${classifiers} --out ${OUT}/x --strengths 1 --strength 1)
run(2 --classifiers ${classifiers} --out ${OUT}/x --probe-hop 0)
run(2 --calibrate-checks --model ${model} --out ${OUT}/x)
run(1 --model ${OUT}/missing.safetensors --classifiers ${classifiers} --data ${DATA} --out ${OUT}/x
    --pairs 2 --trials 1)
