# emulator: the engine. Depends on protocol and plants.
add_library(hil_emulator STATIC
  i2c_bus.cpp record_file.cpp register_file.cpp scenario.cpp scenario_set.cpp scenario_resolve.cpp controller_model.cpp fault_spec.cpp faults.cpp fault_replay.cpp world.cpp device_nodes.cpp plant_models.cpp recorder.cpp engine.cpp
  register_device.cpp bus_decode.cpp mcap_log.cpp devices/md25_core.cpp devices/md25_i2c.cpp devices/invensense_mpu.cpp devices/mpu9150.cpp devices/mpu9250.cpp devices/akm_magnetometer.cpp devices/pci6221.cpp devices/md25_node.cpp devices/invensense_imu_node.cpp
  devices/pci6221_node.cpp devices/signal_chain.cpp plant_specs/bench.cpp plant_specs/balance_robot.cpp
  plant_specs/double_pendulum.cpp plant_specs/maglev.cpp plant_specs/linear_state_space.cpp daq_service.cpp)
add_library(hil::emulator ALIAS hil_emulator)
target_include_directories(hil_emulator PUBLIC $<BUILD_INTERFACE:${HIL_EMULATOR_ROOT}>
  $<INSTALL_INTERFACE:${HIL_INSTALL_INCLUDEDIR}>)
target_link_libraries(hil_emulator PUBLIC hil::protocol hil::plants fmt::fmt
  nlohmann_json::nlohmann_json PRIVATE tomlplusplus::tomlplusplus Boost::headers)

add_subdirectory(server)
# Also linked into libhil_preload.so (the in-process engine).
set_target_properties(hil_emulator PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(hil_emulator PUBLIC cxx_std_20)
