include(GoogleTest)

# hil_unit_test(NAME [PREFIX P] SOURCES...): ctest names are the gtest names, with P before them.
function(hil_unit_test name)
  cmake_parse_arguments(arg "" "PREFIX" "" ${ARGN})
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE HIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} TEST_PREFIX "${arg_PREFIX}" PROPERTIES LABELS unit DISCOVERY_TIMEOUT 30)
endfunction()

hil_unit_test(protocol_test protocol/adapter_profile_test.cpp protocol/smbus_test.cpp
  protocol/emulator_wire_test.cpp protocol/pcap_test.cpp protocol/mcap_test.cpp)
target_link_libraries(protocol_test PRIVATE hil::protocol)

hil_unit_test(plants_test plants/bench_test.cpp plants/balance_robot_test.cpp plants/double_pendulum_test.cpp
  plants/maglev_test.cpp)
target_link_libraries(plants_test PRIVATE hil::plants Boost::headers)

hil_unit_test(emulator_test emulator/i2c_bus_test.cpp emulator/md25_test.cpp
  emulator/mpu9150_test.cpp emulator/plant_adapter_test.cpp emulator/mpu9250_test.cpp emulator/ak8975_test.cpp emulator/register_device_test.cpp emulator/scenario_test.cpp
  emulator/world_test.cpp emulator/recorder_test.cpp emulator/mpu9150_fifo_test.cpp emulator/mpu9150_signal_test.cpp
  emulator/pci6221_test.cpp emulator/engine_test.cpp emulator/maglev_chain_test.cpp
  emulator/scenario_errors_test.cpp emulator/type_records_test.cpp emulator/faults_test.cpp
  emulator/exact_sampling_test.cpp emulator/loop_faults_test.cpp
  emulator/controller_model_test.cpp emulator/bus_decode_test.cpp)
target_link_libraries(emulator_test PRIVATE hil::emulator)

# The live view: its protocol codec and its server against a Beast WebSocket client.
hil_unit_test(live_test PREFIX "live." emulator/live_server_test.cpp)
target_link_libraries(live_test PRIVATE hil_server Boost::headers nlohmann_json::nlohmann_json)

add_subdirectory(integration)

# The run verdict's rules (apps/hil/verdict.cpp, docs/verdict.md).
hil_unit_test(apps_test apps/verdict_test.cpp apps/campaign_test.cpp apps/report_test.cpp)
target_link_libraries(apps_test PRIVATE hil_verdict hil_campaign hil_report)

# The bridge session over a loopback transport into a World (joins emulator and bridge).
hil_unit_test(bridge_test bridge/i2c_session_test.cpp bridge/virtual_clock_test.cpp bridge/socket_transport_test.cpp)
target_link_libraries(bridge_test PRIVATE hil_i2c_session hil_bridge_clock hil_bridge_transport hil::emulator)

# The preload's runtime under threads, in-process and served (no interposers: a plain program).
# scripts/test.sh builds it again with -DHIL_TSAN=ON and runs it under ThreadSanitizer, selecting
# the tests by their prefix (bridge_threads.in_process. and bridge_threads.served.).
set(bridge_threads_prefix_0 in_process)
set(bridge_threads_prefix_1 served)
foreach(mode 0 1)
  set(name bridge_threads_test_${mode})
  hil_unit_test(${name} PREFIX "bridge_threads.${bridge_threads_prefix_${mode}}." bridge/runtime_threads_test.cpp ${PROJECT_SOURCE_DIR}/bridge/preload/preload_runtime.cpp
    ${PROJECT_SOURCE_DIR}/bridge/preload/scheduler.cpp)
  target_compile_definitions(${name} PRIVATE HIL_THREADS_SERVED=${mode})
  target_link_libraries(${name} PRIVATE hil_i2c_session hil_bridge_clock hil_in_process hil_server ${CMAKE_DL_LIBS})
endforeach()

# The exit race (tests/integration/exit_race_probe.c: threads opening and using the bus while
# main returns) with the preload's interposers linked into the program itself, so that under
# ThreadSanitizer (HIL_TSAN) every lock of the fd table, the sessions and the runtime is seen,
# also through the interposed write() of the run's files at exit. Without TSan it is not built.
if(HIL_TSAN)
  add_executable(exit_race_tsan integration/exit_race_probe.c ${PROJECT_SOURCE_DIR}/bridge/preload/preload.cpp
    ${PROJECT_SOURCE_DIR}/bridge/preload/preload_runtime.cpp ${PROJECT_SOURCE_DIR}/bridge/preload/scheduler.cpp
    ${PROJECT_SOURCE_DIR}/bridge/preload/virtual_time.cpp)
  target_include_directories(exit_race_tsan PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(exit_race_tsan PRIVATE hil_i2c_session hil_bridge_clock hil_in_process pthread ${CMAKE_DL_LIBS})
  add_test(NAME bridge_threads.exit_race_tsan
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bridge/run_exit_race.sh $<TARGET_FILE:exit_race_tsan>
            ${PROJECT_SOURCE_DIR}/scenarios/md25_bench.toml 20)
  set_tests_properties(bridge_threads.exit_race_tsan PROPERTIES LABELS unit TIMEOUT 600)
endif()

# Layering (cmake/layers.cmake): a lower layer including a higher one fails to compile; the same
# compile with an allowed header succeeds (so the failure is the include, not the command).
get_target_property(HIL_EIGEN_INCLUDES Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
foreach(case IN ITEMS "protocol_includes_emulator;${HIL_PROTOCOL_ROOT}"
                      "plants_includes_emulator;${HIL_PLANTS_ROOT}"
                      "emulator_includes_bridge;${HIL_EMULATOR_ROOT}"
                      "bridge_front_end_includes_emulator;${HIL_BRIDGE_ROOT}")
  list(GET case 0 name)
  list(GET case 1 root)
  add_test(NAME layering.${name}
    COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -I${root} -I${HIL_EIGEN_INCLUDES}
            ${CMAKE_CURRENT_SOURCE_DIR}/layering/${name}.cpp)
  set_tests_properties(layering.${name} PROPERTIES WILL_FAIL TRUE LABELS unit)
endforeach()
foreach(case IN ITEMS "protocol;${HIL_PROTOCOL_ROOT};protocol/smbus.hpp"
                      "plants;${HIL_PLANTS_ROOT};plants/bench.hpp"
                      "emulator;${HIL_EMULATOR_ROOT};emulator/i2c_target.hpp")
  list(GET case 0 name)
  list(GET case 1 root)
  list(GET case 2 header)
  add_test(NAME layering.${name}_sees_itself
    COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -I${root} -I${HIL_EIGEN_INCLUDES}
            "-DLAYER_HEADER=\"${header}\"" ${CMAKE_CURRENT_SOURCE_DIR}/layering/each_layer_sees_itself.cpp)
  set_tests_properties(layering.${name}_sees_itself PROPERTIES LABELS unit)
endforeach()

# Formatting (scripts/check-format.sh, run first by scripts/test.sh): an unformatted file fails
# the check, a formatted one passes it.
add_test(NAME format.an_unformatted_file_fails
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format.sh ${CMAKE_CURRENT_SOURCE_DIR}/format/unformatted.cpp.txt)
set_tests_properties(format.an_unformatted_file_fails PROPERTIES WILL_FAIL TRUE LABELS unit)
add_test(NAME format.a_formatted_file_passes
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format.sh ${CMAKE_CURRENT_SOURCE_DIR}/format/formatted.cpp.txt)
set_tests_properties(format.a_formatted_file_passes PROPERTIES LABELS unit)
