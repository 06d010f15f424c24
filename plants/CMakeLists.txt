# plants: stateless Eigen models. Depends on Eigen only.
add_library(hil_plants STATIC bench.cpp balance_robot.cpp double_pendulum.cpp maglev.cpp)
add_library(hil::plants ALIAS hil_plants)
target_include_directories(hil_plants PUBLIC $<BUILD_INTERFACE:${HIL_PLANTS_ROOT}>
  $<INSTALL_INTERFACE:${HIL_INSTALL_INCLUDEDIR}>)
target_link_libraries(hil_plants PUBLIC Eigen3::Eigen)
set_target_properties(hil_plants PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(hil_plants PUBLIC cxx_std_20)
