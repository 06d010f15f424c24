# protocol: sans-I/O vocabulary and codecs. Depends on nothing but zlib (MCAP's chunk CRC-32).
# A client-only build (HIL_CLIENT_ONLY) has the wire codecs only: no trace formats, no zlib.
set(HIL_PROTOCOL_SOURCES adapter_profile.cpp smbus.cpp emulator_wire.cpp)
if(NOT HIL_CLIENT_ONLY)
  list(APPEND HIL_PROTOCOL_SOURCES pcap.cpp mcap.cpp)
endif()
add_library(hil_protocol STATIC ${HIL_PROTOCOL_SOURCES})
add_library(hil::protocol ALIAS hil_protocol)
target_include_directories(hil_protocol PUBLIC $<BUILD_INTERFACE:${HIL_PROTOCOL_ROOT}>
  $<INSTALL_INTERFACE:${HIL_INSTALL_INCLUDEDIR}>)
if(NOT HIL_CLIENT_ONLY)
  target_link_libraries(hil_protocol PRIVATE ZLIB::ZLIB)
endif()
set_target_properties(hil_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(hil_protocol PUBLIC cxx_std_20)
