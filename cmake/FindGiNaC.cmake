# FindGiNaC: Debian's libginac-dev (1.8) ships ginac.pc, no CMake config. Creates GiNaC::GiNaC
# (GiNaC and CLN, its arbitrary-precision numbers).
#
# With TSOBS_STATIC_DEPS (tsobs's own build, CMakeLists.txt) the target is the static archives
# libginac.a and libcln.a (in libginac-dev and libcln-dev) with the shared GMP: the program then
# skips the dynamic relocation of two large C++ libraries at every start (docs/design.md §9).
# GMP stays shared because MPFI and MPFR, which have no static archive in Debian here, use it
# too: one copy of it in the process. Without the archives, or without the variable (a consumer
# of the installed package), the shared libraries.
find_package(PkgConfig REQUIRED)
pkg_check_modules(PC_GINAC QUIET IMPORTED_TARGET ginac)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(GiNaC REQUIRED_VARS PC_GINAC_FOUND VERSION_VAR PC_GINAC_VERSION)
if(GiNaC_FOUND AND NOT TARGET GiNaC::GiNaC)
  add_library(GiNaC::GiNaC INTERFACE IMPORTED)
  if(TSOBS_STATIC_DEPS)
    find_library(GINAC_STATIC_LIBRARY NAMES libginac.a HINTS ${PC_GINAC_LIBRARY_DIRS})
    find_library(CLN_STATIC_LIBRARY NAMES libcln.a HINTS ${PC_GINAC_LIBRARY_DIRS})
    find_library(GINAC_GMP_LIBRARY NAMES gmp)
    mark_as_advanced(GINAC_STATIC_LIBRARY CLN_STATIC_LIBRARY GINAC_GMP_LIBRARY)
  endif()
  if(TSOBS_STATIC_DEPS AND GINAC_STATIC_LIBRARY AND CLN_STATIC_LIBRARY AND GINAC_GMP_LIBRARY)
    target_include_directories(GiNaC::GiNaC INTERFACE ${PC_GINAC_INCLUDE_DIRS})
    target_link_libraries(GiNaC::GiNaC INTERFACE ${GINAC_STATIC_LIBRARY} ${CLN_STATIC_LIBRARY} ${GINAC_GMP_LIBRARY})
  else()
    if(TSOBS_STATIC_DEPS)
      message(STATUS "GiNaC: no static libginac.a / libcln.a found; linking the shared libraries")
    endif()
    target_link_libraries(GiNaC::GiNaC INTERFACE PkgConfig::PC_GINAC)
  endif()
endif()
