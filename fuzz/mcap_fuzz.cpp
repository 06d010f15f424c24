// SPDX-License-Identifier: MIT
// libFuzzer target: any bytes read as an MCAP file (protocol/mcap.hpp read_messages, which
// `hil report` reads run.mcap's /loop topic with) without crashing; every message handed out
// lies inside the input, and the count it reports is the number handed out.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "protocol/mcap.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace hil::protocol;
  const std::string_view file(reinterpret_cast<const char*>(data), size);
  std::uint64_t seen = 0;
  const mcap::ReadResult r = mcap::read_messages(file, [&](const mcap::MessageView& m) {
    const char* begin = file.data();
    if (m.data.data() < begin || m.data.data() + m.data.size() > begin + file.size()) std::abort();
    ++seen;
  });
  if (seen != r.messages) std::abort();
  if (r.footer && !r.error.empty()) std::abort();
  return 0;
}
