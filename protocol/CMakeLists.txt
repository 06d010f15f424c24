# protocol: sans-I/O vocabulary and codecs. Depends on nothing but zlib (MCAP's chunk CRC-32).
add_library(hil_protocol STATIC
  adapter_profile.cpp smbus.cpp emulator_wire.cpp pcap.cpp mcap.cpp)
add_library(hil::protocol ALIAS hil_protocol)
target_include_directories(hil_protocol PUBLIC $<BUILD_INTERFACE:${HIL_PROTOCOL_ROOT}>
  $<INSTALL_INTERFACE:${HIL_INSTALL_INCLUDEDIR}>)
target_link_libraries(hil_protocol PRIVATE ZLIB::ZLIB)
set_target_properties(hil_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(hil_protocol PUBLIC cxx_std_20)
