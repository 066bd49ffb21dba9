# NMD: a C++17 engine for recurrent motion models and the Neutral Motion
# Disentanglement style-transfer model. Folders are targets; see docs/architecture.md.
cmake_minimum_required(VERSION 3.20)
project(nmd VERSION 0.1.0 LANGUAGES C CXX)

# Built on its own, nmd builds everything; as a sub-project of a game
# (add_subdirectory), only the inference library nmd::infer and its C ABI
# nmd::c, which need Eigen alone.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(nmd_top_level ON)
else()
  set(nmd_top_level OFF)
endif()
option(NMD_BUILD_TRAINING
  "Build the training and evaluation stack (autograd, layers, io, model, train, transfer, plot, eval)"
  ${nmd_top_level})
option(NMD_BUILD_TESTS "Build the Catch2 tests (needs NMD_BUILD_TRAINING)" ${nmd_top_level})
option(NMD_BUILD_BENCHMARKS "Build the benchmarks (needs NMD_BUILD_TRAINING)" ${nmd_top_level})
option(NMD_BUILD_TOOLS "Build the nmd command-line program (needs NMD_BUILD_TRAINING)" ${nmd_top_level})
option(NMD_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(NMD_OPENMP "Use OpenMP for the two-thread kernels of the training stack" ${nmd_top_level})
# -march=native for the project's own targets; the installed C library takes it
# only with NMD_NATIVE_INSTALL, so a libnmd_c copied to another CPU still runs.
option(NMD_NATIVE "Compile for this machine's CPU (-march=native)" ${nmd_top_level})
option(NMD_NATIVE_INSTALL "Compile the installed libnmd_c with -march=native too" OFF)
# Data-parallel `nmd train` over MPI (docs/distributed.md): on by default when
# nmd is the top-level project and an MPI is found, off (with a message) when not.
set(nmd_mpi_default OFF)
set(MPI_CXX_SKIP_MPICXX TRUE)  # the C API only, not the deprecated C++ bindings
if(nmd_top_level AND NMD_BUILD_TRAINING AND NOT DEFINED NMD_MPI)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    set(nmd_mpi_default ON)
  else()
    message(STATUS "nmd: no MPI found, NMD_MPI is OFF: nmd train runs as one process "
                   "(install libopenmpi-dev and openmpi-bin for mpirun -np N nmd train)")
  endif()
endif()
option(NMD_MPI "Data-parallel nmd train over MPI (needs NMD_BUILD_TRAINING)" ${nmd_mpi_default})
option(NMD_WERROR "Treat warnings as errors" OFF)
option(NMD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT NMD_BUILD_TRAINING AND (NMD_BUILD_TESTS OR NMD_BUILD_BENCHMARKS OR NMD_BUILD_TOOLS))
  message(FATAL_ERROR "NMD_BUILD_TESTS, NMD_BUILD_BENCHMARKS and NMD_BUILD_TOOLS need NMD_BUILD_TRAINING")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
if(NMD_BUILD_TRAINING AND NMD_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
endif()
if(NMD_MPI)
  if(NOT NMD_BUILD_TRAINING)
    message(FATAL_ERROR "NMD_MPI needs NMD_BUILD_TRAINING")
  endif()
  find_package(MPI REQUIRED COMPONENTS CXX)
endif()
if(NMD_BUILD_TOOLS OR NMD_BUILD_BENCHMARKS OR NMD_BUILD_TESTS)
  find_package(spdlog REQUIRED)
  find_package(cxxopts REQUIRED)
endif()

# Flags shared by every project target (not forced on projects that embed us):
# nmd::warnings (warnings, -Werror, sanitizers), and nmd::options, which adds
# -march=native under NMD_NATIVE.
add_library(nmd_warnings INTERFACE)
add_library(nmd::warnings ALIAS nmd_warnings)
target_compile_options(nmd_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor>)
# GCC 12's avx512fintrin.h trips -W(maybe-)uninitialized inside Eigen's packet math
# with -march=native (GCC bug 105593: the deliberate self-initialisation in
# _mm512_undefined_*; fixed in GCC 13), which -Werror turns into a build failure
# (-Wmaybe-uninitialized at -O3, -Wuninitialized at -O2 in the sanitizer build).
# A build with -DNMD_NATIVE=OFF keeps both warnings for real uninitialised reads.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13 AND NMD_NATIVE)
  target_compile_options(nmd_warnings INTERFACE -Wno-maybe-uninitialized -Wno-uninitialized)
endif()
if(NMD_WERROR)
  target_compile_options(nmd_warnings INTERFACE $<$<CXX_COMPILER_ID:GNU,Clang>:-Werror>)
endif()
if(NMD_SANITIZE)
  target_compile_options(nmd_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                         -fno-sanitize-recover=undefined)
  target_link_options(nmd_warnings INTERFACE -fsanitize=address,undefined)
endif()
# The project owns its threads: Eigen's own OpenMP parallelism stays off.
target_compile_definitions(nmd_warnings INTERFACE EIGEN_DONT_PARALLELIZE)
add_library(nmd_options INTERFACE)
add_library(nmd::options ALIAS nmd_options)
target_link_libraries(nmd_options INTERFACE nmd::warnings)
if(NMD_NATIVE)
  target_compile_options(nmd_options INTERFACE -march=native)
endif()

add_subdirectory(core)
if(NMD_BUILD_TRAINING)
  add_subdirectory(autograd)
  add_subdirectory(layers)
  add_subdirectory(io)
endif()
add_subdirectory(nmd)
if(NMD_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(NMD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NMD_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
