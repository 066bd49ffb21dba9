# nmd::eval: the evaluation of style-transfer models (spec "Evaluation"): the
# content, style and style-dynamics classifiers trained with our engine, the
# heterogeneous pair sampler, CRA/SRA/SRA-dyn with the calibration rows, the
# report and its figures.
add_library(nmd_eval
  src/classifier.cpp
  src/classifier_set.cpp
  src/train_classifier.cpp
  src/pairs.cpp
  src/metrics.cpp
  src/grounding.cpp
  src/decisive.cpp
  src/probes.cpp
  src/foot_figure.cpp
  src/position_features.cpp
  src/protocol.cpp
  src/report.cpp
  src/figures.cpp
)
add_library(nmd::eval ALIAS nmd_eval)
target_include_directories(nmd_eval PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# nmd::plot draws the figures; OpenSSL's libcrypto computes the sha256 of the files a report names.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(nmd_eval PUBLIC nmd::transfer nmd::layers nmd::io PRIVATE nmd::plot OpenSSL::Crypto nmd::options)
