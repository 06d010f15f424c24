# SPDX-License-Identifier: MIT
# Cross-compiling for arm64 (a Raspberry Pi 3/4/5 with a 64-bit OS) with Debian's
# crossbuild-essential-arm64 (docs/client-only.md). Used for the client-only build:
#   cmake -S . -B build-arm64 -DHIL_CLIENT_ONLY=ON -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# Libraries and packages of the target's architecture only; programs (cmake, git) of the build
# machine. Headers: the cross compiler's own, then /usr/include (arch-independent ones).
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# Runs the target's programs where qemu-user is installed (try_run, tests).
find_program(HIL_QEMU_AARCH64 qemu-aarch64-static qemu-aarch64)
if(HIL_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${HIL_QEMU_AARCH64};-L;/usr/aarch64-linux-gnu)
endif()
