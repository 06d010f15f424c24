# Reference programs written as a user would for the real rig: libc + Linux UAPI only.
add_executable(bench_demo controllers/bench_demo/bench_demo.c)
target_link_libraries(bench_demo PRIVATE m)
set_target_properties(bench_demo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

add_executable(balance_pid controllers/balance_pid/balance_pid.c)
target_link_libraries(balance_pid PRIVATE m)
set_target_properties(balance_pid PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

add_executable(imu_driver imu_driver/imu_driver.c)
target_link_libraries(imu_driver PRIVATE m)
set_target_properties(imu_driver PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# DAQ controllers: libc + NIDAQmx.h (our own header), linked against the drop-in libnidaqmx.
add_executable(double_pendulum_lqr controllers/double_pendulum_lqr/double_pendulum_lqr.c)
target_include_directories(double_pendulum_lqr PRIVATE ${PROJECT_SOURCE_DIR}/bridge/daqmx)
target_link_libraries(double_pendulum_lqr PRIVATE hil_nidaqmx m)
set_target_properties(double_pendulum_lqr PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin
  SKIP_BUILD_RPATH ON)

# The comedi controller: comedilib (Debian's libcomedi-dev) only, as on a Linux real-time rig.
# Built where comedilib is found for the target (a cross build without arm64's libcomedi skips it).
find_library(HIL_COMEDILIB comedi)
if(HIL_COMEDILIB)
  add_executable(double_pendulum_lqr_comedi
                 controllers/double_pendulum_lqr_comedi/double_pendulum_lqr_comedi.c)
  target_link_libraries(double_pendulum_lqr_comedi PRIVATE ${HIL_COMEDILIB} m)
  set_target_properties(double_pendulum_lqr_comedi PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
else()
  message(STATUS "comedilib not found for ${CMAKE_SYSTEM_PROCESSOR}: double_pendulum_lqr_comedi "
                 "is not built (Debian: libcomedi-dev)")
endif()

add_executable(maglev_posicast controllers/maglev_posicast/maglev_posicast.c)
target_include_directories(maglev_posicast PRIVATE ${PROJECT_SOURCE_DIR}/bridge/daqmx)
target_link_libraries(maglev_posicast PRIVATE hil_nidaqmx m)
set_target_properties(maglev_posicast PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin
  SKIP_BUILD_RPATH ON)
