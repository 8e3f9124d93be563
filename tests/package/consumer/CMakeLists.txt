# A program of a tsobs user (docs/design.md §9, README "Using tsobs from CMake"): it designs an
# observer with the design pipeline and exits 0 only when verify proved it (on the
# add_subdirectory route: checks a committed gains file against its model). Built by
# tests/package/*.sh in two ways, with this project's own flags (no -march=native):
#   TSOBS_CONSUMER_ROUTE=package       find_package(tsobs REQUIRED) against an install prefix
#   TSOBS_CONSUMER_ROUTE=subdirectory  add_subdirectory(TSOBS_SOURCE_DIR): tsobs built from source
cmake_minimum_required(VERSION 3.22)
project(tsobs_consumer LANGUAGES CXX)

set(TSOBS_CONSUMER_ROUTE "package" CACHE STRING "package | subdirectory")
if(TSOBS_CONSUMER_ROUTE STREQUAL "package")
  set(TSOBS_REQUIRED_VERSION 0.1 CACHE STRING "The tsobs version find_package asks for")
  find_package(tsobs ${TSOBS_REQUIRED_VERSION} REQUIRED)
elseif(TSOBS_CONSUMER_ROUTE STREQUAL "subdirectory")
  if(NOT IS_DIRECTORY "${TSOBS_SOURCE_DIR}")
    message(FATAL_ERROR "TSOBS_SOURCE_DIR: not a directory: '${TSOBS_SOURCE_DIR}'")
  endif()
  # EXCLUDE_FROM_ALL: only the libraries the consumer links are built.
  add_subdirectory(${TSOBS_SOURCE_DIR} tsobs EXCLUDE_FROM_ALL)
else()
  message(FATAL_ERROR "TSOBS_CONSUMER_ROUTE: '${TSOBS_CONSUMER_ROUTE}' is neither 'package' nor 'subdirectory'")
endif()

# Deliberately no C++ standard here: tsobs::model carries cxx_std_20 to whoever links it.
# The package route designs with the pipeline and has verify prove it (main.cpp); the
# subdirectory route, which compiles what it links from source, checks a committed gains file
# against its model with the model library alone (model_main.cpp), so that its test builds one
# library instead of four.
if(TSOBS_CONSUMER_ROUTE STREQUAL "package")
  add_executable(consumer main.cpp)
  target_link_libraries(consumer PRIVATE tsobs::pipeline)
else()
  add_executable(consumer model_main.cpp)
  target_link_libraries(consumer PRIVATE tsobs::model)
endif()
