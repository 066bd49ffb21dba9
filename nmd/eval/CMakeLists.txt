# nmd::eval: the evaluation of style-transfer models (spec "Evaluation"): the
# content, style and style-dynamics classifiers trained with our engine, the
# heterogeneous pair sampler, CRA/SRA/SRA-dyn with the calibration rows, the
# report and its figures.
add_library(nmd_eval
  src/classifier.cpp
  src/classifier_set.cpp
  src/train_classifier.cpp
)
add_library(nmd::eval ALIAS nmd_eval)
target_include_directories(nmd_eval PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(nmd_eval PUBLIC nmd::pipeline PRIVATE nmd::options)
# The figures need the PNG library of nmd/plot; without it the report has no figures.
if(TARGET nmd::plot AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/figures.cpp)
  target_sources(nmd_eval PRIVATE src/figures.cpp)
  target_link_libraries(nmd_eval PRIVATE nmd::plot)
  target_compile_definitions(nmd_eval PUBLIC NMD_EVAL_HAS_PLOT=1)
endif()
