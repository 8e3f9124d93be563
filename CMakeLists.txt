cmake_minimum_required(VERSION 3.22)
project(tsobs VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Release by default, only when tsobs is the project being built: under add_subdirectory the
# build type is the parent's (a cache FORCE here would change it for the whole build).
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Added with add_subdirectory, tsobs defaults to its libraries alone (README "Using tsobs from
# CMake"): no program, tests, benchmark or install rules unless the parent asks for them.
option(TSOBS_BUILD_CLI "Build the tsobs program" ${PROJECT_IS_TOP_LEVEL})
option(TSOBS_BUILD_TESTS "Build the Catch2 test suite (needs TSOBS_BUILD_CLI)" ${PROJECT_IS_TOP_LEVEL})
option(TSOBS_BUILD_BENCHMARKS "Build the solve-time benchmark (needs TSOBS_BUILD_CLI)" ${PROJECT_IS_TOP_LEVEL})
option(TSOBS_INSTALL "Generate the install rules and the CMake package (tsobsConfig.cmake)" ${PROJECT_IS_TOP_LEVEL})
option(TSOBS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# Link the static archives of GiNaC, CLN and CHOLMOD that Debian ships (cmake/FindGiNaC.cmake,
# FindSuiteSparse.cmake): `tsobs --version` took 10.0 ms with the shared libraries and 7.6 ms
# with the archives, Ipopt still linked, medians of 150 alternating runs (docs/design.md §9).
# Only tsobs's own build: a parent project (add_subdirectory) or a package consumer keeps the
# shared libraries unless it sets the option.
option(TSOBS_STATIC_DEPS "Link GiNaC, CLN and CHOLMOD from their static archives where Debian has them" ${PROJECT_IS_TOP_LEVEL})
option(TSOBS_NATIVE_ARCH "Compile for the CPU of the build machine (-march=native); OFF: a portable x86-64 binary" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)  # CMAKE_INSTALL_INCLUDEDIR in the targets' install interface

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
if(TSOBS_BUILD_CLI)
  find_package(CLI11 REQUIRED)
endif()
find_package(Threads REQUIRED)      # the barrier's worker threads (synth/src/barrier/parallel.hpp)
find_package(Ipopt REQUIRED)        # cmake/FindIpopt.cmake (pkg-config only in Debian's 3.11)
find_package(SuiteSparse REQUIRED)  # cmake/FindSuiteSparse.cmake (CHOLMOD)
find_package(GiNaC REQUIRED)        # cmake/FindGiNaC.cmake: plant-file expressions (docs/design.md §11)
find_package(MPFI REQUIRED)         # cmake/FindMPFI.cmake: outward-rounded interval enclosures

# -march=native lets Eigen's dense kernels use the build machine's vector units (AVX2/FMA,
# AVX-512): the barrier backend's FJRM solve takes about 20 % less time (measured on the benchmark
# machine, docs/design.md §8). Both options are directory-scoped: under add_subdirectory they reach
# tsobs's own targets, never the parent's. Code compiled without them (a consumer's) can still
# share Eigen objects with the libraries because the alignment Eigen uses is fixed for everyone by
# the tsobs::eigen_abi target below, not by the vector width (docs/design.md §9). -ffp-contract=off keeps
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
  # The product's code (libraries, CLI, fuzz targets) is instrumented with AddressSanitizer and
  # UBSan; the test harness (the targets with TSOBS_TEST_HARNESS, tests/CMakeLists.txt) is not:
  # instrumenting it is what made this build slow to compile (clang 14, test_conditions.cpp at
  # -O1: 13 s plain, 18.5 s with ASan, 28–38 s with ASan + UBSan and -g1), and the errors the
  # stage is for are the product's. Every executable links both runtimes, so the product's code
  # is checked whichever program calls it.
  set(_tsobs_harness $<BOOL:$<TARGET_PROPERTY:TSOBS_TEST_HARNESS>>)
  target_compile_options(tsobs_warnings INTERFACE
                         "$<$<NOT:${_tsobs_harness}>:-fsanitize=address$<COMMA>undefined;-fno-omit-frame-pointer;-fno-sanitize-recover=undefined>")
  target_link_options(tsobs_warnings INTERFACE -fsanitize=address,undefined)
endif()

# The Eigen ABI of tsobs (docs/design.md §9). By default Eigen derives its alignment from the
# vector unit it compiles for: with AVX-512 (this -march=native) heap blocks are 64-byte aligned
# by its own aligned malloc and fixed-size objects 64-byte aligned; for generic x86-64 heap blocks
# come straight from malloc (16 bytes) and fixed-size objects are 16-byte aligned. A matrix
# allocated on one side and freed or resized on the other then corrupts the heap ("double free
# or corruption"). Fixing both numbers for every translation unit that sees a tsobs header makes
# the layout independent of the flags: 64 for heap blocks (the widest x86-64 vector, so every
# build uses the same aligned malloc) and 16 for fixed-size objects (the generic default; tsobs
# uses dynamic sizes only). PUBLIC through tsobs::model, so a consumer gets them with any tsobs
# target; tsobs/model/eigen_abi.hpp refuses to compile with any other values.
add_library(tsobs_eigen_abi INTERFACE)
add_library(tsobs::eigen_abi ALIAS tsobs_eigen_abi)
set_target_properties(tsobs_eigen_abi PROPERTIES EXPORT_NAME eigen_abi)
target_link_libraries(tsobs_eigen_abi INTERFACE Eigen3::Eigen)
set(TSOBS_EIGEN_MAX_ALIGN_BYTES 64)
set(TSOBS_EIGEN_MAX_STATIC_ALIGN_BYTES 16)
target_compile_definitions(tsobs_eigen_abi INTERFACE EIGEN_MAX_ALIGN_BYTES=${TSOBS_EIGEN_MAX_ALIGN_BYTES}
                                                     EIGEN_MAX_STATIC_ALIGN_BYTES=${TSOBS_EIGEN_MAX_STATIC_ALIGN_BYTES})

# The build id (synth/src/plugin_abi.hpp): made once per build tree and kept in its cache, so the
# ipopt plugin is accepted by the programs of the build that made it and by no other.
if(NOT TSOBS_BUILD_ID)
  string(RANDOM LENGTH 16 ALPHABET 0123456789abcdef _tsobs_build_id)
  set(TSOBS_BUILD_ID "${PROJECT_VERSION}-${_tsobs_build_id}" CACHE INTERNAL "Build id of this build tree (the ipopt plugin's check)")
endif()

add_subdirectory(model)
add_subdirectory(synth)
add_subdirectory(verify)
add_subdirectory(codegen)
add_subdirectory(pipeline)
if(TSOBS_BUILD_CLI)
  add_subdirectory(cli)
endif()
if(TSOBS_INSTALL)
  include(cmake/install.cmake)
endif()

if((TSOBS_BUILD_TESTS OR TSOBS_BUILD_BENCHMARKS) AND NOT TSOBS_BUILD_CLI)
  message(FATAL_ERROR "TSOBS_BUILD_TESTS and TSOBS_BUILD_BENCHMARKS need TSOBS_BUILD_CLI=ON (they run the tsobs program)")
endif()
if(TSOBS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TSOBS_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
