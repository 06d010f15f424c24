# SPDX-License-Identifier: MIT
# What `cmake --install` installs, the CMake package and pkg-config file that export the
# emulator and plant libraries, and the Debian package (`cpack -G DEB`). The layout, relative to
# the prefix, is docs/install.md's; hil finds its own files relative to its executable, so an
# install tree works wherever it is copied.
include(CMakePackageConfigHelpers)
# Two components, two Debian packages: hil-bridge (runtime: hil and what it runs, scenarios,
# docs) and hil-bridge-dev (what a program compiles and links against).
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME runtime)

# hil, and what it starts: the preload and the drop-in NI-DAQmx library in a private library
# folder (never on the linker's path: a program that links NI's real libnidaqmx keeps finding
# NI's), the reference controllers in a private libexec folder (not commands on PATH).
install(TARGETS hil RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS hil_preload LIBRARY DESTINATION ${HIL_INSTALL_PRIVATE_LIBDIR})
install(TARGETS hil_nidaqmx LIBRARY DESTINATION ${HIL_INSTALL_PRIVATE_LIBDIR} NAMELINK_COMPONENT dev)
install(TARGETS bench_demo balance_pid imu_driver double_pendulum_lqr maglev_posicast
        RUNTIME DESTINATION ${HIL_INSTALL_CONTROLLERDIR})
if(TARGET double_pendulum_lqr_comedi)
  install(TARGETS double_pendulum_lqr_comedi RUNTIME DESTINATION ${HIL_INSTALL_CONTROLLERDIR})
endif()
install(FILES ${PROJECT_SOURCE_DIR}/bridge/daqmx/NIDAQmx.h DESTINATION ${HIL_INSTALL_INCLUDEDIR}
        COMPONENT dev)

# Scenarios and the example experiments keep their relative places (a campaign plan names its
# scenario as ../../../scenarios/X.toml), with the controllers' sources and the Wireshark
# dissector beside them.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenarios/ DESTINATION ${HIL_INSTALL_SHAREDIR}/scenarios
        FILES_MATCHING PATTERN "*.toml")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/examples/ DESTINATION ${HIL_INSTALL_SHAREDIR}/examples
        PATTERN CMakeLists.txt EXCLUDE)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/tools/wireshark/ DESTINATION ${HIL_INSTALL_SHAREDIR}/wireshark)
set(HIL_INSTALL_DOCDIR ${CMAKE_INSTALL_DATADIR}/doc/hil-bridge)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${HIL_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${HIL_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/bridge/daqmx/README.md DESTINATION ${HIL_INSTALL_DOCDIR}
        RENAME daqmx.md)
# Debian's place for the licence: /usr/share/doc/<package>/copyright.
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${HIL_INSTALL_DOCDIR} RENAME copyright)

# The libraries a project embeds to build a World of its own: hil::protocol, hil::plants,
# hil::emulator (static), their headers under include/hil-bridge as the sources include them
# ("emulator/world.hpp").
set_target_properties(hil_protocol PROPERTIES EXPORT_NAME protocol)
set_target_properties(hil_plants PROPERTIES EXPORT_NAME plants)
set_target_properties(hil_emulator PROPERTIES EXPORT_NAME emulator)
install(TARGETS hil_protocol hil_plants hil_emulator EXPORT hil_bridge_targets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
# `cmake --install --strip` and the package strip what install(TARGETS) leaves alone: the debug
# information of the static libraries (most of their size in a RelWithDebInfo build).
foreach(layer IN ITEMS protocol plants emulator)
  install(CODE "if(CMAKE_INSTALL_DO_STRIP)
    execute_process(COMMAND ${CMAKE_STRIP} --strip-debug
      \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/libhil_${layer}.a\")
  endif()" COMPONENT dev)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${layer}/ DESTINATION ${HIL_INSTALL_INCLUDEDIR}/${layer}
          COMPONENT dev FILES_MATCHING PATTERN "*.hpp" PATTERN server EXCLUDE)
endforeach()
set(HIL_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/hil_bridge)
install(EXPORT hil_bridge_targets NAMESPACE hil:: FILE hil_bridgeTargets.cmake
        DESTINATION ${HIL_INSTALL_CMAKEDIR} COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/hil_bridgeConfig.cmake.in
  ${PROJECT_BINARY_DIR}/hil_bridgeConfig.cmake INSTALL_DESTINATION ${HIL_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/hil_bridgeConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/hil_bridgeConfig.cmake
              ${PROJECT_BINARY_DIR}/hil_bridgeConfigVersion.cmake
        DESTINATION ${HIL_INSTALL_CMAKEDIR} COMPONENT dev)
# pkg-config: the same libraries; the prefix is found from the .pc file's own place.
file(RELATIVE_PATH HIL_PC_TO_PREFIX ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(${PROJECT_SOURCE_DIR}/cmake/hil-bridge.pc.in ${PROJECT_BINARY_DIR}/hil-bridge.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/hil-bridge.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
        COMPONENT dev)

# The Debian packages, prefix /usr: hil-bridge's dependencies come from dpkg-shlibdeps (the
# private library folder is searched too: the DAQmx controllers need libnidaqmx.so.1);
# hil-bridge-dev's are the headers its libraries' headers include.
set(CPACK_GENERATOR DEB)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME hil-bridge)
set(CPACK_DEBIAN_DEV_PACKAGE_NAME hil-bridge-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "hil-bridge (= ${PROJECT_VERSION}), libeigen3-dev, libfmt-dev, nlohmann-json3-dev, libtomlplusplus-dev, libboost-dev, zlib1g-dev")
set(CPACK_DEBIAN_DEV_DESCRIPTION
    "hil-bridge's emulator, plant and protocol libraries (static) with their headers, CMake package and pkg-config file, and NIDAQmx.h for programs linked against the drop-in libnidaqmx.")
set(CPACK_PACKAGE_NAME hil-bridge)
set(CPACK_PACKAGE_VENDOR "hil-bridge")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Hardware-in-the-loop bridge: unchanged controllers against emulated I2C and DAQ devices")
set(CPACK_PACKAGE_DESCRIPTION
    "hil runs a controller binary unchanged against emulated devices (MD25, MPU-9150/9250, NI PCI-6221 through a drop-in NI-DAQmx library) driven by numerical plant models, in virtual or wall time, and judges the run.")
set(CPACK_PACKAGE_CONTACT "hil-bridge maintainers <hil-bridge@localhost>")
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${PROJECT_BINARY_DIR}/lib)
include(CPack)
