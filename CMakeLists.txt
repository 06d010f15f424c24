cmake_minimum_required(VERSION 3.25)
project(hil_bridge VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# An optimised build unless asked otherwise (a bare `cmake -S . -B build` is not a debug build).
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Debug, Release, RelWithDebInfo or MinSizeRel" FORCE)
  message(STATUS "CMAKE_BUILD_TYPE was not set: Release")
endif()

# Where `cmake --install` and the .deb put things (docs/install.md). Libraries go to Debian's
# multiarch folder (lib/x86_64-linux-gnu) for every prefix, so the package and a prefix install
# have one layout; hil finds its files relative to its own executable.
if(CMAKE_LIBRARY_ARCHITECTURE AND NOT DEFINED CACHE{CMAKE_INSTALL_LIBDIR})
  set(CMAKE_INSTALL_LIBDIR lib/${CMAKE_LIBRARY_ARCHITECTURE} CACHE PATH "Object code libraries (lib/<multiarch>)")
endif()
include(GNUInstallDirs)
# Private folders: the preload and the drop-in libnidaqmx.so.1 never shadow NI's real driver
# system-wide; the reference controllers are not commands on PATH.
set(HIL_INSTALL_PRIVATE_LIBDIR ${CMAKE_INSTALL_LIBDIR}/hil-bridge)
set(HIL_INSTALL_CONTROLLERDIR ${CMAKE_INSTALL_LIBEXECDIR}/hil-bridge)
set(HIL_INSTALL_SHAREDIR ${CMAKE_INSTALL_DATADIR}/hil-bridge)
set(HIL_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/hil-bridge)

option(HIL_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer (unit tests only)" OFF)
option(HIL_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(HIL_BENCH "Build benchmarks" ON)
option(HIL_TSAN "Build with ThreadSanitizer: the runtime's threaded tests (bridge_threads_test)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(HIL_FUZZ)
  # Instrument every library the fuzz targets link; the targets add -fsanitize=fuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(HIL_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  # The runtime's own locks take TSan's interceptors (not libc's functions behind them), so TSan
  # sees every happens-before edge the bridge relies on.
  add_compile_definitions(HIL_REAL_SYNC_DIRECT=1)
elseif(HIL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# The controller side only (docs/client-only.md): the preload and the drop-in libnidaqmx.so.1 with
# the socket transport, for a controller on a Raspberry Pi against `hil serve` elsewhere. No
# emulator, no Eigen, Boost, spdlog or zlib; cross-compiles with cmake/aarch64-linux-gnu.cmake.
option(HIL_CLIENT_ONLY "Build only the controller-side libraries (no emulator, no hil)" OFF)
if(HIL_CLIENT_ONLY)
  include(cmake/client_only.cmake)
  return()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(GTest REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

include(cmake/layers.cmake)
add_subdirectory(protocol)
add_subdirectory(plants)
add_subdirectory(emulator)
add_subdirectory(bridge)
add_subdirectory(apps/hil)
add_subdirectory(examples)
add_subdirectory(tools)

enable_testing()
add_subdirectory(tests)
if(HIL_BENCH AND NOT HIL_SANITIZE AND NOT HIL_TSAN)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(HIL_FUZZ)
  add_subdirectory(fuzz)
endif()

if(NOT HIL_FUZZ)
  include(cmake/install.cmake)
endif()
