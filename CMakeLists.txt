cmake_minimum_required(VERSION 3.18)
project(mhslide VERSION 0.1.0 LANGUAGES CXX C)

option(MHSLIDE_OPENMP "Build with OpenMP threads" ON)
option(MHSLIDE_WERROR "Treat warnings as errors" OFF)
option(MHSLIDE_TESTS "Build the Catch2 test suite" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# -O3 without -ffast-math: results must be reproducible and NaN checks must work.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CLI11 REQUIRED)
if(MHSLIDE_OPENMP)
  find_package(OpenMP REQUIRED)
endif()

# Version and git hash for --version and provenance.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE MHSLIDE_GIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT MHSLIDE_GIT)
  set(MHSLIDE_GIT "unknown")
endif()
configure_file(lib/core/version.hpp.in ${CMAKE_BINARY_DIR}/generated/mhslide/version.hpp @ONLY)

file(GLOB_RECURSE MHSLIDE_LIB_SOURCES CONFIGURE_DEPENDS lib/*.cpp)
add_library(mhslide STATIC ${MHSLIDE_LIB_SOURCES})
target_include_directories(mhslide PUBLIC ${CMAKE_SOURCE_DIR}/lib ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(mhslide PUBLIC Eigen3::Eigen HDF5::HDF5 CLI11::CLI11)
target_compile_options(mhslide PUBLIC -Wall -Wextra -march=x86-64-v2)
# Our loops carry the OpenMP threads; Eigen's own OpenMP in sparse products only spins (fluid_bench).
target_compile_definitions(mhslide PUBLIC EIGEN_DONT_PARALLELIZE)
if(MHSLIDE_WERROR)
  target_compile_options(mhslide PUBLIC -Werror)
endif()
if(MHSLIDE_OPENMP)
  target_link_libraries(mhslide PUBLIC OpenMP::OpenMP_CXX)
endif()

foreach(tool deposit carve-slope consolidate calibrate-biaxial shake-couple dem-bench)
  string(REPLACE "-" "_" src ${tool})
  add_executable(${tool} tools/${src}.cpp)
  target_link_libraries(${tool} PRIVATE mhslide)
endforeach()
add_executable(postprocess tools/postprocess.cpp)
target_link_libraries(postprocess PRIVATE mhslide)

if(MHSLIDE_TESTS)
  find_package(Catch2 2 REQUIRED)
  find_package(SUNDIALS REQUIRED)
  include(CTest)
  include(Catch)
  file(GLOB_RECURSE MHSLIDE_TEST_SOURCES CONFIGURE_DEPENDS tests/*.cpp)
  add_executable(mhslide_tests ${MHSLIDE_TEST_SOURCES})
  target_link_libraries(mhslide_tests PRIVATE mhslide Catch2::Catch2 SUNDIALS::cvode SUNDIALS::nvecserial)
  target_compile_definitions(mhslide_tests PRIVATE
    MHSLIDE_BIN_DIR="${CMAKE_BINARY_DIR}/bin" MHSLIDE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # One ctest entry per TEST_CASE, labelled by its primary tag, with a timeout so a hung test
  # cannot stall CI. Every test case carries exactly one of [unit], [verification], [stage].
  catch_discover_tests(mhslide_tests TEST_SPEC "[unit]" TEST_PREFIX "unit: "
    PROPERTIES LABELS unit TIMEOUT 120 WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  catch_discover_tests(mhslide_tests TEST_SPEC "[verification]" TEST_PREFIX "verification: "
    PROPERTIES LABELS verification TIMEOUT 300 WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  catch_discover_tests(mhslide_tests TEST_SPEC "[stage]" TEST_PREFIX "stage: "
    PROPERTIES LABELS stage TIMEOUT 600 WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
endif()

# Benchmarks (bench/): the fluid step's cost on the paper-scale grid.
add_executable(fluid-bench bench/fluid_bench.cpp)
target_link_libraries(fluid-bench PRIVATE mhslide)
# accuracy-bench (bench/accuracy_bench.cpp): error against wall time per resolution (issue 7); its
# ejection and contact references integrate with SUNDIALS CVODE.
find_package(SUNDIALS REQUIRED)
add_executable(accuracy-bench bench/accuracy_bench.cpp)
target_link_libraries(accuracy-bench PRIVATE mhslide SUNDIALS::cvode SUNDIALS::nvecserial)
# slope-accuracy (bench/slope_accuracy.cpp): the demo slope's surface profile and runout against a
# finer reference, from the shake-couple runs of bench/slope-accuracy.sh (make -f Makefile.cases slope-accuracy).
add_executable(slope-accuracy bench/slope_accuracy.cpp)
target_link_libraries(slope-accuracy PRIVATE mhslide)
# fuzz-inputs (bench/fuzz_inputs.cpp): mutated states, checkpoints and case files against every tool
# that reads them (issue 17; make -f Makefile.cases fuzz, and a seeded slice in the test suite).
add_executable(fuzz-inputs bench/fuzz_inputs.cpp)
target_link_libraries(fuzz-inputs PRIVATE mhslide)
target_compile_definitions(fuzz-inputs PRIVATE MHSLIDE_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
