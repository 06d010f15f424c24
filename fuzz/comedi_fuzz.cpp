// SPDX-License-Identifier: MIT
// libFuzzer target: whatever a program hands the preload's /dev/comedi0 (any ioctl number, any
// structure, any pointers inside it, reads of any size), the comedi front end (bridge/comedi)
// must not crash or hang: bad memory is EFAULT, a bad request an errno, as the kernel answers.
// The engine behind it is the real one: DAQ requests are served by serve_daq against a World
// with two PCI-6221 boards. Input: a sequence of operations
//   [op u8][request index or count u8][arena offset u8][arena bytes (64)]
// where op selects ioctl / read / write; the arena is the program's memory, and a pointer inside
// a structure that is a small number (< arena size) is taken as an offset into it, any other
// value as an address the program may not use.
#include <sys/ioctl.h>

#include <comedi.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "bridge/comedi/comedi_file.hpp"
#include "emulator/daq_service.hpp"
#include "emulator/scenario.hpp"
#include "emulator/world.hpp"

namespace {

const char* kScenario = R"(
[plant]
type = "linear_state_space"
[plant.params]
states = ["shaft_rad"]
inputs = ["u"]
outputs = ["shaft_rad", "loop_v"]
A = [[0.0]]
B = [[1.0]]
C = [[1.0], [0.0]]
D = [[0.0], [1.0]]
[[device]]
name = "Dev1"
type = "pci6221"
[device.options]
ctr0_pulses_per_rev = 2000
[[device]]
name = "Dev2"
type = "pci6221"
[[wire]]
from = "Dev1.ao0"
to = "plant.u"
[[wire]]
from = "plant.loop_v"
to = "Dev1.ai1"
[[wire]]
from = "plant.shaft_rad"
to = "Dev1.ctr0_encoder"
)";

constexpr std::size_t kArena = 4096;

/// The program's memory: an arena; a pointer is an offset into it when small, else unusable.
class Arena final : public hil::bridge::user::Memory {
 public:
  std::array<std::uint8_t, kArena> bytes{};
  std::uint8_t* at(const void* p, std::size_t n) {
    const auto v = reinterpret_cast<std::uintptr_t>(p);
    const auto base = reinterpret_cast<std::uintptr_t>(bytes.data());
    std::size_t off = 0;
    if (v >= base && v - base <= kArena)
      off = v - base;
    else if (v < kArena)
      off = v;
    else
      return nullptr;
    return n <= kArena - off ? bytes.data() + off : nullptr;
  }
  bool read(void* dst, const void* src, std::size_t n) override {
    std::uint8_t* p = at(src, n);
    if (p == nullptr) return false;
    std::memcpy(dst, p, n);
    return true;
  }
  bool write(void* dst, const void* src, std::size_t n) override {
    std::uint8_t* p = at(dst, n);
    if (p == nullptr) return false;
    std::memcpy(p, src, n);
    return true;
  }
};

/// The engine: serve_daq on a World, on a clock that moves 0.1 ms per call and to every wait.
class Engine final : public hil::bridge::Runtime {
 public:
  explicit Engine(const hil::emulator::Scenario& s) : world_(s) {}
  const hil::protocol::wire::HelloReply* hello(std::string&) override { return nullptr; }
  int call(hil::protocol::wire::Frame& request, hil::protocol::wire::Frame& reply,
           std::chrono::milliseconds, std::string&) override {
    now_ += 100'000;
    world_.advance_to(hil::emulator::SimTime(now_));
    const auto* q = std::get_if<hil::protocol::wire::DaqRequest>(&request.body);
    if (q == nullptr) return EIO;
    reply.body = hil::emulator::serve_daq(world_, *q);
    return 0;
  }
  bool virtual_time() override { return true; }
  std::int64_t monotonic_ns() override { return now_; }
  void wait_until_monotonic(std::int64_t deadline) override {
    // (bounded: a wait far ahead is one of the fuzzer's, not a run's)
    now_ = std::max(now_, std::min(deadline, now_ + 50'000'000));
    world_.advance_to(hil::emulator::SimTime(now_));
  }
  int wait_interruptible(std::int64_t deadline) override {
    wait_until_monotonic(deadline);
    return 0;
  }
  void deliver_pending() override {}
  std::string describe() override { return "fuzz engine"; }
  void record(const char*, std::uint64_t, const std::string&) override {}

 private:
  hil::emulator::World world_;
  std::int64_t now_ = 0;
};

constexpr std::array<unsigned long, 19> kRequests{
    COMEDI_DEVINFO,  COMEDI_SUBDINFO,  COMEDI_CHANINFO,  COMEDI_RANGEINFO, COMEDI_LOCK,
    COMEDI_UNLOCK,   COMEDI_CANCEL,    COMEDI_CMD,       COMEDI_CMDTEST,   COMEDI_INSNLIST,
    COMEDI_INSN,     COMEDI_BUFCONFIG, COMEDI_BUFINFO,   COMEDI_POLL,      COMEDI_SETRSUBD,
    COMEDI_SETWSUBD, COMEDI_DEVCONFIG, COMEDI_INSN | 1u, 0x6499u};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace hil;
  static const emulator::Scenario scenario = emulator::parse_scenario(kScenario, "fuzz.toml");
  Engine engine(scenario);
  Arena arena;
  bridge::comedi::File file(bridge::comedi::make_device(engine, "Dev1", 0));
  constexpr std::size_t kChunk = 64;
  std::size_t i = 0;
  int ops = 0;
  while (i + 3 <= size && ++ops < 64) {
    const std::uint8_t op = data[i], which = data[i + 1], offset = data[i + 2];
    i += 3;
    const std::size_t n = std::min(kChunk, size - i);
    std::memcpy(arena.bytes.data() + offset * 8u % (kArena - kChunk), data + i, n);
    i += n;
    void* arg = arena.bytes.data() + offset * 8u % (kArena - kChunk);
    switch (op % 4) {
      case 0:
      case 1: {
        const unsigned long request = kRequests[which % kRequests.size()];
        // _IO requests take their argument by value (a subdevice index).
        const bool by_value = request == COMEDI_LOCK || request == COMEDI_UNLOCK ||
                              request == COMEDI_CANCEL || request == COMEDI_POLL ||
                              request == COMEDI_SETRSUBD || request == COMEDI_SETWSUBD;
        (void)file.ioctl(request, by_value ? which % 20u : reinterpret_cast<unsigned long>(arg),
                         arena);
        break;
      }
      case 2:
        (void)file.read(arg, which * 16u, (op & 0x10) != 0, arena);
        break;
      default:
        (void)file.write(which);
        break;
    }
  }
  return 0;
}
