# Integration tests: Debian's unchanged i2c-tools and python3-smbus/smbus2, and small C
# programs, run through `hil exec` against `hil serve scenarios/md25_bench.toml`.
add_executable(i2c_errno_probe i2c_errno_probe.c)
add_executable(i2c_loop_probe i2c_loop_probe.c)
add_executable(fault_probe fault_probe.c)
# Virtual-time test controllers: libc only.
add_executable(vtime_probe vtime_probe.c)
target_link_libraries(vtime_probe PRIVATE pthread)
add_executable(cpu_burner cpu_burner.c)
add_executable(verdict_probe verdict_probe.c)
add_executable(exit_race_probe exit_race_probe.c)
target_link_libraries(exit_race_probe PRIVATE pthread)
add_executable(preload_probe preload_probe.c)
target_compile_options(preload_probe PRIVATE -Wno-stringop-overflow -Wno-stringop-overread)  # bad pointers on purpose
add_executable(threads_probe threads_probe.c)
target_link_libraries(threads_probe PRIVATE pthread)
add_executable(threads_cpp_probe threads_cpp_probe.cpp)
target_link_libraries(threads_cpp_probe PRIVATE pthread)
# The same program linked statically: LD_PRELOAD cannot reach it (hil run must say so).
add_executable(verdict_probe_static verdict_probe.c)
target_link_options(verdict_probe_static PRIVATE -static)
# The seccomp bridge (docs/seccomp.md): programs LD_PRELOAD cannot reach. The errno probe and the
# robot's reference controller linked statically (glibc, and musl below), the reference
# controller with raw system calls, and the bridge's file-semantics probe in each form.
add_executable(i2c_errno_probe_static i2c_errno_probe.c)
target_link_options(i2c_errno_probe_static PRIVATE -static)
add_executable(balance_pid_static ${PROJECT_SOURCE_DIR}/examples/controllers/balance_pid/balance_pid.c)
target_link_libraries(balance_pid_static PRIVATE m)
target_link_options(balance_pid_static PRIVATE -static)
add_executable(balance_pid_raw ${PROJECT_SOURCE_DIR}/examples/controllers/balance_pid/balance_pid.c)
target_compile_options(balance_pid_raw PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/raw_syscalls.h)
target_link_libraries(balance_pid_raw PRIVATE m)
add_executable(seccomp_vtime_probe_static seccomp_vtime_probe.c)
target_link_options(seccomp_vtime_probe_static PRIVATE -static)
add_executable(seccomp_probe_static seccomp_probe.c)
target_link_libraries(seccomp_probe_static PRIVATE pthread)
target_link_options(seccomp_probe_static PRIVATE -static)
add_executable(seccomp_probe_raw seccomp_probe.c)
target_compile_definitions(seccomp_probe_raw PRIVATE RAW_SYSCALLS)
target_link_libraries(seccomp_probe_raw PRIVATE pthread)
foreach(probe seccomp_probe_static seccomp_probe_raw)
  target_compile_options(${probe} PRIVATE -Wno-stringop-overflow)  # bad pointers on purpose
endforeach()
set_target_properties(i2c_errno_probe_static balance_pid_static balance_pid_raw seccomp_probe_static
  seccomp_vtime_probe_static
  seccomp_probe_raw PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# musl (Debian's musl-tools): its own headers, plus the kernel's UAPI folders only.
find_program(HIL_MUSL_GCC musl-gcc)
if(HIL_MUSL_GCC)
  set(musl_uapi ${CMAKE_CURRENT_BINARY_DIR}/musl-uapi)
  file(MAKE_DIRECTORY ${musl_uapi})
  foreach(folder linux asm-generic)
    file(CREATE_LINK /usr/include/${folder} ${musl_uapi}/${folder} SYMBOLIC)
  endforeach()
  file(CREATE_LINK /usr/include/${CMAKE_LIBRARY_ARCHITECTURE}/asm ${musl_uapi}/asm SYMBOLIC)
  foreach(pair "balance_pid_musl;${PROJECT_SOURCE_DIR}/examples/controllers/balance_pid/balance_pid.c"
               "seccomp_probe_musl;${CMAKE_CURRENT_SOURCE_DIR}/seccomp_probe.c")
    list(GET pair 0 name)
    list(GET pair 1 source)
    add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/bin/${name}
      COMMAND ${HIL_MUSL_GCC} -O2 -static -Wno-stringop-overflow -isystem ${musl_uapi} -o
              ${PROJECT_BINARY_DIR}/bin/${name} ${source} -lm -pthread
      DEPENDS ${source} COMMENT "musl-gcc -static ${name}")
    add_custom_target(${name} ALL DEPENDS ${PROJECT_BINARY_DIR}/bin/${name})
  endforeach()
else()
  message(WARNING "musl-gcc not found: the musl-static seccomp tests fail (scripts/setup.sh "
                  "installs musl-tools)")
endif()

set_target_properties(i2c_errno_probe i2c_loop_probe fault_probe vtime_probe cpu_burner verdict_probe verdict_probe_static threads_probe threads_cpp_probe preload_probe exit_race_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

if(NOT HIL_SANITIZE)
  foreach(module test_golden_runs test_i2c_tools test_python_clients test_faults test_pcap test_balance_robot test_imu_driver
                 test_daqmx test_double_pendulum test_virtual_time test_maglev test_verdict test_threads
                 test_docs test_abuse test_preload test_fault_injection test_loop_faults test_margin
                 test_campaign test_campaign_slurm test_experiments test_wireshark test_mcap test_report
                 test_live test_install test_seccomp test_docker test_serve_token test_client_only
                 test_comedi)
    add_test(NAME integration.${module}
      COMMAND /usr/bin/python3 run_module.py ${module}
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(integration.${module} PROPERTIES
      LABELS integration TIMEOUT 300
      ENVIRONMENT "HIL_BIN_DIR=${PROJECT_BINARY_DIR}/bin;HIL_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
  endforeach()
  # Wall-clock control loops: keep other tests off the CPU while they run.
  set_tests_properties(integration.test_balance_robot integration.test_double_pendulum integration.test_seccomp
    integration.test_docker
    PROPERTIES RUN_SERIAL TRUE)
  # Builds the arm64 client-only tree (build/client-arm64) on its first run.
  set_tests_properties(integration.test_client_only PROPERTIES TIMEOUT 900)
endif()

# NI-DAQmx conformance program: libc + our NIDAQmx.h, linked against the drop-in library.
add_executable(daqmx_conformance daqmx_conformance.c)
target_include_directories(daqmx_conformance PRIVATE ${PROJECT_SOURCE_DIR}/bridge/daqmx)
target_link_libraries(daqmx_conformance PRIVATE hil_nidaqmx m)
set_target_properties(daqmx_conformance PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin SKIP_BUILD_RPATH ON)
add_executable(margin_p_controller margin_p_controller.c)
target_include_directories(margin_p_controller PRIVATE ${PROJECT_SOURCE_DIR}/bridge/daqmx)
target_link_libraries(margin_p_controller PRIVATE hil_nidaqmx)
set_target_properties(margin_p_controller PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin SKIP_BUILD_RPATH ON)
add_executable(daqmx_error_probe daqmx_error_probe.c)
target_include_directories(daqmx_error_probe PRIVATE ${PROJECT_SOURCE_DIR}/bridge/daqmx)
target_link_libraries(daqmx_error_probe PRIVATE hil_nidaqmx)
set_target_properties(daqmx_error_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin SKIP_BUILD_RPATH ON)

# comedi conformance: comedilib (Debian's libcomedi-dev) and libc only, served /dev/comedi0.
find_library(HIL_COMEDILIB_TEST comedi)
if(HIL_COMEDILIB_TEST)
  add_executable(comedi_conformance comedi_conformance.c)
  target_link_libraries(comedi_conformance PRIVATE ${HIL_COMEDILIB_TEST} m)
  set_target_properties(comedi_conformance PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()
