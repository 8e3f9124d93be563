# FindSuiteSparse: CHOLMOD from Debian's libsuitesparse-dev (no CMake config in Debian 12).
# Creates the IMPORTED target SuiteSparse::CHOLMOD.
#
# With TSOBS_STATIC_DEPS (tsobs's own build, CMakeLists.txt) the target is the static archives of
# CHOLMOD and the orderings it calls (AMD, CAMD, COLAMD, CCOLAMD, SuiteSparse_config), all in
# libsuitesparse-dev, with the shared METIS, LAPACK, BLAS (whichever the alternatives system
# selects) and libgomp that CHOLMOD calls: fewer shared libraries to load at every start of the
# program (docs/design.md §9). Otherwise, or when an archive is missing, the shared libraries.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY cholmod)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(SuiteSparse REQUIRED_VARS CHOLMOD_INCLUDE_DIR CHOLMOD_LIBRARY SUITESPARSE_CONFIG_LIBRARY)
if(SuiteSparse_FOUND AND NOT TARGET SuiteSparse::CHOLMOD)
  set(_tsobs_cholmod_static FALSE)
  if(TSOBS_STATIC_DEPS)
    set(_tsobs_cholmod_static TRUE)
    set(_tsobs_cholmod_archives)
    foreach(lib cholmod amd camd colamd ccolamd suitesparseconfig)
      string(TOUPPER ${lib} _up)
      find_library(SUITESPARSE_${_up}_STATIC_LIBRARY NAMES lib${lib}.a)
      mark_as_advanced(SUITESPARSE_${_up}_STATIC_LIBRARY)
      if(SUITESPARSE_${_up}_STATIC_LIBRARY)
        list(APPEND _tsobs_cholmod_archives ${SUITESPARSE_${_up}_STATIC_LIBRARY})
      else()
        set(_tsobs_cholmod_static FALSE)
      endif()
    endforeach()
    # Debian's libmetis-dev is not a dependency of libsuitesparse-dev: the runtime library alone.
    find_library(SUITESPARSE_METIS_LIBRARY NAMES metis libmetis.so.5)
    find_library(SUITESPARSE_LAPACK_LIBRARY NAMES lapack)
    find_library(SUITESPARSE_BLAS_LIBRARY NAMES blas)
    find_library(SUITESPARSE_GOMP_LIBRARY NAMES gomp libgomp.so.1)
    mark_as_advanced(SUITESPARSE_METIS_LIBRARY SUITESPARSE_LAPACK_LIBRARY SUITESPARSE_BLAS_LIBRARY SUITESPARSE_GOMP_LIBRARY)
    foreach(v METIS LAPACK BLAS GOMP)
      if(NOT SUITESPARSE_${v}_LIBRARY)
        set(_tsobs_cholmod_static FALSE)
      endif()
    endforeach()
    if(NOT _tsobs_cholmod_static)
      message(STATUS "SuiteSparse: a static archive or a library CHOLMOD calls is missing; linking the shared CHOLMOD")
    endif()
  endif()
  if(_tsobs_cholmod_static)
    add_library(SuiteSparse::CHOLMOD INTERFACE IMPORTED)
    set_target_properties(SuiteSparse::CHOLMOD PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${CHOLMOD_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES "${_tsobs_cholmod_archives};${SUITESPARSE_METIS_LIBRARY};${SUITESPARSE_LAPACK_LIBRARY};${SUITESPARSE_BLAS_LIBRARY};${SUITESPARSE_GOMP_LIBRARY};m")
  else()
    add_library(SuiteSparse::CHOLMOD UNKNOWN IMPORTED)
    set_target_properties(SuiteSparse::CHOLMOD PROPERTIES
      IMPORTED_LOCATION "${CHOLMOD_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${CHOLMOD_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES "${SUITESPARSE_CONFIG_LIBRARY}")
  endif()
  unset(_tsobs_cholmod_static)
  unset(_tsobs_cholmod_archives)
endif()
mark_as_advanced(CHOLMOD_INCLUDE_DIR CHOLMOD_LIBRARY SUITESPARSE_CONFIG_LIBRARY)
