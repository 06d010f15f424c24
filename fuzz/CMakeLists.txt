# libFuzzer targets (configure with clang and -DHIL_FUZZ=ON; see scripts/fuzz.sh).
foreach(target wire_fuzz world_fuzz daq_fuzz)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(wire_fuzz PRIVATE hil::protocol)
target_link_libraries(world_fuzz PRIVATE hil::emulator)
target_link_libraries(daq_fuzz PRIVATE hil::emulator)
