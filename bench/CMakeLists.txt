# Benchmarks. Figures are ratios against a baseline measured in the same run.
add_executable(bridge_bench bridge_bench.cpp)
set_target_properties(bridge_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

add_executable(emulator_bench emulator_bench.cpp)
target_link_libraries(emulator_bench PRIVATE hil::emulator hil::plants benchmark::benchmark Boost::headers)
target_compile_definitions(emulator_bench PRIVATE HIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(emulator_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

add_executable(daqmx_bench daqmx_bench.c)
target_include_directories(daqmx_bench PRIVATE ${PROJECT_SOURCE_DIR}/bridge/daqmx)
target_link_libraries(daqmx_bench PRIVATE hil_nidaqmx)
set_target_properties(daqmx_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin SKIP_BUILD_RPATH ON)

add_executable(register_read_bench register_read_bench.c)
set_target_properties(register_read_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
find_library(HIL_COMEDILIB_BENCH comedi)
if(HIL_COMEDILIB_BENCH)
  add_executable(comedi_read_bench comedi_read_bench.c)
  target_link_libraries(comedi_read_bench PRIVATE ${HIL_COMEDILIB_BENCH})
  set_target_properties(comedi_read_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()

# What the machine charges for process starts, page faults and wake-ups (read beside
# campaign_bench.py and live_bench.py).
add_executable(machine_bench machine_bench.c)
target_link_libraries(machine_bench PRIVATE Threads::Threads)
set_target_properties(machine_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# The seccomp bridge against the preload (bench/run_seccomp_bench.sh): one source, two links.
add_executable(seccomp_bench seccomp_bench.c)
add_executable(seccomp_bench_static seccomp_bench.c)
target_link_options(seccomp_bench_static PRIVATE -static)
set_target_properties(seccomp_bench seccomp_bench_static PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# What any Foxglove WebSocket server pays to show the robot's run to one viewer (live_bench.py).
add_executable(live_floor live_floor.c)
target_link_libraries(live_floor PRIVATE OpenSSL::Crypto)
set_target_properties(live_floor PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# What a filter costs the calls it lets through, inside one process (run_seccomp_bench.sh).
if(TARGET hil_seccomp)
  add_executable(seccomp_filter_bench seccomp_filter_bench.cpp)
  target_link_libraries(seccomp_filter_bench PRIVATE hil_seccomp)
  set_target_properties(seccomp_filter_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()
