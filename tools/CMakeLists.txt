# The `nmd` command-line program: one executable, one source file per sub-command.
add_executable(nmd
  src/main.cpp
  src/cmd_convert.cpp
  src/cmd_data.cpp
  src/cli.cpp
  src/foot_lock_options.cpp
  src/interrupt.cpp
  src/cmd_train.cpp
  src/cmd_transfer.cpp
  src/cmd_encode.cpp
  src/cmd_export.cpp
  src/cmd_train_classifiers.cpp
  src/cmd_eval.cpp
  src/cmd_view.cpp
  src/cmd_feet.cpp
)
target_link_libraries(nmd PRIVATE nmd::eval nmd::plot nmd::train nmd::transfer nmd::view nmd::io spdlog::spdlog cxxopts::cxxopts nmd::options)
set_target_properties(nmd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# The viewer bundle `nmd view` inlines into its pages (built with the program).
add_subdirectory(viewer)
if(TARGET nmd_viewer_bundle)
  add_dependencies(nmd nmd_viewer_bundle)
endif()
