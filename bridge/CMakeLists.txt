# bridge: front ends at the controller's edge. Depends on protocol only.
add_library(hil_bridge_transport STATIC socket_transport.cpp)
add_library(hil::bridge_transport ALIAS hil_bridge_transport)
target_include_directories(hil_bridge_transport PUBLIC ${HIL_BRIDGE_ROOT})
target_link_libraries(hil_bridge_transport PUBLIC hil::protocol)
set_target_properties(hil_bridge_transport PROPERTIES POSITION_INDEPENDENT_CODE ON)

# /dev/comediN (bridge/comedi) is served with the comedi UAPI's own header, <comedi.h>.
include(CheckIncludeFileCXX)
check_include_file_cxx(comedi.h HIL_HAVE_COMEDI_H)
if(NOT HIL_HAVE_COMEDI_H)
  message(FATAL_ERROR "<comedi.h> not found by ${CMAKE_CXX_COMPILER} (install Debian's "
                      "libcomedi-dev; scripts/setup.sh does)")
endif()
add_library(hil_i2c_session STATIC preload/i2c_session.cpp preload/user_memory.cpp preload/i2c_path.cpp
  comedi/comedi_file.cpp)
target_link_libraries(hil_i2c_session PUBLIC hil::bridge_transport)
set_target_properties(hil_i2c_session PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(NOT HIL_CLIENT_ONLY)
  # The seccomp bridge (bridge/seccomp/supervisor.hpp): /dev/i2c-N for static and raw-syscall
  # programs, served from hil itself with the preload's i2c-dev semantics.
  add_library(hil_seccomp STATIC seccomp/supervisor.cpp seccomp/target_clock.cpp)
  target_link_libraries(hil_seccomp PUBLIC hil_i2c_session hil_bridge_clock Threads::Threads
                                           ${CMAKE_DL_LIBS})
endif()

add_library(hil_bridge_clock STATIC virtual_clock.cpp)
target_include_directories(hil_bridge_clock PUBLIC ${HIL_BRIDGE_ROOT})
target_link_libraries(hil_bridge_clock PUBLIC hil::protocol)
set_target_properties(hil_bridge_clock PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(HIL_CLIENT_ONLY)
  # No engine in the controller's process: the preload reaches `hil serve` over HIL_CONNECT only.
  add_library(hil_in_process INTERFACE)
  target_compile_definitions(hil_in_process INTERFACE HIL_CLIENT_ONLY=1)
  target_link_libraries(hil_in_process INTERFACE fmt::fmt)
else()
  # The one place a front end meets an engine in the same process (docs/architecture.md).
  add_library(hil_in_process STATIC in_process/in_process_engine.cpp)
  target_include_directories(hil_in_process PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(hil_in_process PUBLIC hil::emulator fmt::fmt)
  set_target_properties(hil_in_process PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

add_library(hil_preload SHARED preload/preload.cpp preload/process.cpp preload/preload_runtime.cpp preload/scheduler.cpp
  preload/threads.cpp preload/virtual_time.cpp preload/bundled_libs.cpp)
target_link_libraries(hil_preload PRIVATE hil_i2c_session hil_bridge_clock hil_in_process ${CMAKE_DL_LIBS})
set_target_properties(hil_preload PROPERTIES
  OUTPUT_NAME hil_preload
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
# The interposer must not be built with sanitizers: it is loaded into programs that are not.
target_compile_options(hil_preload PRIVATE -fno-sanitize=all)
# No C++ shared library: libstdc++ and libgcc linked in (hidden by --exclude-libs), fmt's and
# toml++'s compiled parts built in (preload/bundled_libs.cpp), so --as-needed drops libfmt.so and
# libtomlplusplus.so: a C controller loads no libstdc++.so (docs/campaigns.md "Performance").
target_link_options(hil_preload PRIVATE -fno-sanitize=all -Wl,--no-undefined -Wl,--exclude-libs,ALL
  -Wl,--as-needed -static-libstdc++ -static-libgcc
  -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/preload/preload.map)
set_property(TARGET hil_preload APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/preload/preload.map)

# The drop-in NI-DAQmx library: SONAME libnidaqmx.so.1 and a libnidaqmx.so link in build/lib.
add_library(hil_nidaqmx SHARED daqmx/library.cpp daqmx/api_tasks.cpp daqmx/api_properties.cpp daqmx/api_events.cpp
                             daqmx/api_attributes.cpp)
target_include_directories(hil_nidaqmx PRIVATE ${HIL_BRIDGE_ROOT})
target_link_libraries(hil_nidaqmx PRIVATE hil::protocol fmt::fmt ${CMAKE_DL_LIBS})
set_target_properties(hil_nidaqmx PROPERTIES
  OUTPUT_NAME nidaqmx VERSION 1.0.0 SOVERSION 1
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
target_compile_options(hil_nidaqmx PRIVATE -fno-sanitize=all)
target_link_options(hil_nidaqmx PRIVATE -fno-sanitize=all -Wl,--no-undefined -Wl,--exclude-libs,ALL)
