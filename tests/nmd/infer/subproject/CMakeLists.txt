# A game that adds nmd with add_subdirectory and uses only the inference
# library and its C ABI. Configured by tests/nmd/infer/subproject_test.cmake
# with every dependency but Eigen hidden (CMAKE_DISABLE_FIND_PACKAGE_*), so a
# find_package of any of them in nmd's embedded build fails the configure.
cmake_minimum_required(VERSION 3.20)
project(nmd_game LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
add_subdirectory(${NMD_SOURCE} nmd)
foreach(target nmd_io nmd_autograd nmd_layers nmd_model nmd_train nmd_transfer nmd_plot nmd_eval nmd)
  if(TARGET ${target})
    message(FATAL_ERROR "the embedded nmd build defines ${target}: only infer and capi were asked for")
  endif()
endforeach()
if(DEFINED NMD_STB_INCLUDE_DIR OR DEFINED CACHE{NMD_STB_INCLUDE_DIR})
  message(FATAL_ERROR "the embedded nmd build looked for stb")
endif()
add_executable(game_c ${CMAKE_CURRENT_SOURCE_DIR}/../consumer/consumer.c)
target_link_libraries(game_c PRIVATE nmd::c)
add_executable(game_cpp ${CMAKE_CURRENT_SOURCE_DIR}/../consumer/consumer.cpp)
target_link_libraries(game_cpp PRIVATE nmd::infer)
target_compile_options(game_cpp PRIVATE -fno-exceptions -fno-rtti)
