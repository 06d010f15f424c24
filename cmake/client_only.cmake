# SPDX-License-Identifier: MIT
# The client-only build (-DHIL_CLIENT_ONLY=ON, docs/client-only.md): the controller's side of a
# remote run. libhil_preload.so and libnidaqmx.so.1 with the socket transport, and nothing of
# the engine: a controller on a Raspberry Pi reaches `hil serve --listen tcp:…` on another
# machine through HIL_CONNECT. Needs a C++20 compiler, and fmt's and nlohmann-json's headers
# (libfmt-dev, nlohmann-json3-dev: their headers serve every architecture, so a cross build
# uses the build machine's); fmt is used header-only, so no fmt library of the target's
# architecture is needed. Cross-compile for arm64 with
#   cmake -S . -B build-arm64 -DHIL_CLIENT_ONLY=ON -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake
find_package(Threads REQUIRED)
include(CheckIncludeFileCXX)
foreach(header IN ITEMS fmt/format.h nlohmann/json.hpp)
  string(MAKE_C_IDENTIFIER ${header} var)
  check_include_file_cxx(${header} HIL_HAVE_${var})
  if(NOT HIL_HAVE_${var})
    message(FATAL_ERROR "HIL_CLIENT_ONLY: <${header}> not found by ${CMAKE_CXX_COMPILER} "
                        "(install Debian's libfmt-dev and nlohmann-json3-dev)")
  endif()
endforeach()
add_library(hil_fmt_header_only INTERFACE)
target_compile_definitions(hil_fmt_header_only INTERFACE FMT_HEADER_ONLY=1)
add_library(fmt::fmt ALIAS hil_fmt_header_only)

include(cmake/layers.cmake)
add_subdirectory(protocol)
add_subdirectory(bridge)
add_subdirectory(examples)  # the reference controllers, for the target's architecture

# Installed as in the full build (docs/install.md): the private library folder, and NIDAQmx.h.
install(TARGETS hil_preload LIBRARY DESTINATION ${HIL_INSTALL_PRIVATE_LIBDIR})
install(TARGETS hil_nidaqmx LIBRARY DESTINATION ${HIL_INSTALL_PRIVATE_LIBDIR})
install(TARGETS bench_demo balance_pid imu_driver double_pendulum_lqr maglev_posicast
        RUNTIME DESTINATION ${HIL_INSTALL_CONTROLLERDIR})
if(TARGET double_pendulum_lqr_comedi)
  install(TARGETS double_pendulum_lqr_comedi RUNTIME DESTINATION ${HIL_INSTALL_CONTROLLERDIR})
endif()
install(FILES ${PROJECT_SOURCE_DIR}/bridge/daqmx/NIDAQmx.h DESTINATION ${HIL_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hil-bridge
        RENAME copyright)
message(STATUS "HIL_CLIENT_ONLY: libhil_preload.so and libnidaqmx.so.1 for ${CMAKE_SYSTEM_PROCESSOR}")
