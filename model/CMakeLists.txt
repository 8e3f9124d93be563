file(GLOB TSOBS_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tsobs_model ${TSOBS_MODEL_SOURCES})
add_library(tsobs::model ALIAS tsobs_model)
set_target_properties(tsobs_model PROPERTIES EXPORT_NAME model)  # tsobs::model when installed too
target_include_directories(tsobs_model PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tsobs_model PUBLIC tsobs::eigen_abi nlohmann_json::nlohmann_json PRIVATE GiNaC::GiNaC MPFI::MPFI $<BUILD_INTERFACE:tsobs_warnings>)
target_compile_definitions(tsobs_model PUBLIC TSOBS_VERSION="${PROJECT_VERSION}")
# The public headers are C++20 (std::span in condition.hpp): carried to whoever links.
target_compile_features(tsobs_model PUBLIC cxx_std_20)
