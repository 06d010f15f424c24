# The version and commit this hil was built from, refreshed at every build.
set(HIL_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
add_custom_target(hil_version_file
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${HIL_VERSION_CPP} -DVERSION=${PROJECT_VERSION}
          -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${HIL_VERSION_CPP}
  COMMENT "hil version")

add_executable(hil main.cpp run.cpp serve.cpp inspect.cpp verdict.cpp run_dir.cpp provenance.cpp ${HIL_VERSION_CPP})
add_dependencies(hil hil_version_file)
target_link_libraries(hil PRIVATE hil::server hil::bridge_transport CLI11::CLI11 spdlog::spdlog fmt::fmt
  nlohmann_json::nlohmann_json OpenSSL::Crypto)
target_include_directories(hil PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(hil PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
add_dependencies(hil hil_preload hil_nidaqmx)
