cmake_minimum_required(VERSION 3.22)
project(tsobs VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TSOBS_BUILD_TESTS "Build the Catch2 test suite" ON)
option(TSOBS_BUILD_BENCHMARKS "Build the solve-time benchmark" ON)
option(TSOBS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TSOBS_NATIVE_ARCH "Compile for the CPU of the build machine (-march=native); OFF: a portable x86-64 binary" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Ipopt REQUIRED)        # cmake/FindIpopt.cmake (pkg-config only in Debian's 3.11)
find_package(SuiteSparse REQUIRED)  # cmake/FindSuiteSparse.cmake (CHOLMOD)
find_package(GiNaC REQUIRED)        # cmake/FindGiNaC.cmake: plant-file expressions (docs/design.md §11)
find_package(MPFI REQUIRED)         # cmake/FindMPFI.cmake: outward-rounded interval enclosures

# -march=native lets Eigen's dense kernels use the build machine's vector units (AVX2/FMA,
# AVX-512): the barrier backend's FJRM solve takes about 20 % less time (measured on the benchmark
# machine, docs/design.md §8). It applies to every target alike: Eigen objects compiled with different
# vector widths must not meet in one program (their alignment differs). -ffp-contract=off keeps
# our own scalar expressions rounded operation by operation, the model verify/'s rounding-error
# bounds are stated in (GCC would otherwise fuse a*b + c in C++ code; Eigen's explicit FMA
# kernels round once where the bounds allow two, so they stay valid).
if(TSOBS_NATIVE_ARCH)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native TSOBS_HAVE_MARCH_NATIVE)
  if(TSOBS_HAVE_MARCH_NATIVE)
    add_compile_options(-march=native)
  else()
    message(STATUS "tsobs: the compiler does not take -march=native; building for the generic target")
  endif()
endif()
add_compile_options(-ffp-contract=off)

add_library(tsobs_warnings INTERFACE)
target_compile_options(tsobs_warnings INTERFACE -Wall -Wextra)
# GCC 12 reports -Wrestrict false positives inside libstdc++'s std::string operator+ at -O2
# (GCC bug 105651, fixed in GCC 13); they are not in our code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(tsobs_warnings INTERFACE -Wno-restrict)
  # With -march=native, GCC 12 flags the self-initialised `__m256d __Y = __Y;` of its own
  # avxintrin.h (_mm256_undefined_pd) as maybe-uninitialized wherever Eigen inlines it: thousands
  # of identical warnings, none in our code (GCC bug 105593, fixed in GCC 13).
  if(TSOBS_NATIVE_ARCH)
    target_compile_options(tsobs_warnings INTERFACE -Wno-maybe-uninitialized)
  endif()
endif()
if(TSOBS_SANITIZE)
  target_compile_options(tsobs_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(tsobs_warnings INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(model)
add_subdirectory(synth)
add_subdirectory(verify)
add_subdirectory(codegen)
add_subdirectory(pipeline)
add_subdirectory(cli)

if(TSOBS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TSOBS_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
