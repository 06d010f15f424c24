# SPDX-License-Identifier: MIT
# A project of a user's that embeds hil-bridge's World, built against an installed hil-bridge
# only (tests/integration/test_install.py): find_package(hil_bridge) and hil::emulator.
cmake_minimum_required(VERSION 3.25)
project(hil_consumer LANGUAGES CXX)
find_package(hil_bridge 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE hil::emulator)
