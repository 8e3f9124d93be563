# FindGiNaC: Debian's libginac-dev (1.8) ships ginac.pc, no CMake config. Creates GiNaC::GiNaC
# (GiNaC and CLN, its arbitrary-precision numbers).
find_package(PkgConfig REQUIRED)
pkg_check_modules(PC_GINAC QUIET IMPORTED_TARGET ginac)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(GiNaC REQUIRED_VARS PC_GINAC_FOUND VERSION_VAR PC_GINAC_VERSION)
if(GiNaC_FOUND AND NOT TARGET GiNaC::GiNaC)
  add_library(GiNaC::GiNaC INTERFACE IMPORTED)
  target_link_libraries(GiNaC::GiNaC INTERFACE PkgConfig::PC_GINAC)
endif()
