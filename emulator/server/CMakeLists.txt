add_library(hil_server STATIC server.cpp live_server.cpp foxglove.cpp)
add_library(hil::server ALIAS hil_server)
target_link_libraries(hil_server PUBLIC hil::emulator PRIVATE Boost::headers spdlog::spdlog
  nlohmann_json::nlohmann_json)
