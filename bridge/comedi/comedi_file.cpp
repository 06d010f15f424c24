// SPDX-License-Identifier: MIT
#include "bridge/comedi/comedi_file.hpp"

#include <sys/ioctl.h>

#include <comedi.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <vector>

#include "bridge/comedi/ni_pcimio.hpp"
#include "bridge/preload/real_sync.hpp"
#include "protocol/daq.hpp"
#include "protocol/emulator_wire.hpp"
#include "protocol/pci6221_facts.hpp"

namespace hil::bridge::comedi {

namespace wire = protocol::wire;
namespace daq = protocol::daq;

namespace {

constexpr std::size_t kSubdevs = kSubdevices.size();
/// The most samples one instruction may carry (the comedi core's limit on insn.n).
constexpr unsigned kMaxSamples = 65536;
/// Channel specs per DAQ request (the wire's limit).
constexpr std::size_t kPerRequest = 255;
constexpr std::uint32_t kDisabled = NI_GPCT_DISABLED_GATE_SELECT;  // = the disabled other select

/// A failed call: the errno the kernel would answer.
struct Errno {
  int code;
};

void say(const std::string& text) {
  const std::string line = "hil-bridge: " + text + "\n";
  ::syscall(SYS_write, STDERR_FILENO, line.data(), line.size());  // not through our write()
}

unsigned chan_of(unsigned chanspec) { return CR_CHAN(chanspec); }
unsigned range_of(unsigned chanspec) { return CR_RANGE(chanspec); }
unsigned aref_of(unsigned chanspec) { return CR_AREF(chanspec); }

/// A PFI line from an NI_USUAL_PFI_SELECT value (PFI0–9: 1 + n, PFI10–15: 0x0B + n).
std::optional<std::uint8_t> pfi_of_select(std::uint32_t select) {
  if (select >= 1 && select <= 10) return static_cast<std::uint8_t>(select - 1);
  if (select >= 0x0B + 10 && select <= 0x0B + 15) return static_cast<std::uint8_t>(select - 0x0B);
  return std::nullopt;
}
std::uint32_t pfi_select(std::uint8_t pfi) { return pfi < 10 ? 1u + pfi : 0x0Bu + pfi; }

std::string hex(std::uint32_t v) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  do {
    s.insert(s.begin(), kDigits[v & 0xF]);
    v >>= 4;
  } while (v != 0);
  return s;
}

/// An AI chanspec as the wire's channel: AREF_GROUND is RSE, AREF_COMMON NRSE, AREF_DIFF DIFF.
wire::DaqChannelSpec ai_spec(unsigned chanspec) {
  wire::DaqChannelSpec ch;
  ch.kind = daq::ChannelKind::kAi;
  ch.index = static_cast<std::uint8_t>(chan_of(chanspec));
  ch.range = static_cast<std::uint8_t>(range_of(chanspec));
  ch.terminal = aref_of(chanspec) == AREF_DIFF     ? daq::AiTerminal::kDiff
                : aref_of(chanspec) == AREF_COMMON ? daq::AiTerminal::kNrse
                                                   : daq::AiTerminal::kRse;
  return ch;
}

/// comedi's unsigned sample of a 16-bit two's-complement converter code (0 = −full scale).
lsampl_t unsigned_of(std::uint32_t code) {
  const auto c = static_cast<std::int32_t>(code);
  return static_cast<lsampl_t>(std::clamp(c + 32768, 0, 65535));
}

/// One general-purpose counter as INSN_CONFIG has set it up (ni_tio's registers).
struct Counter {
  std::uint32_t mode = 0;  ///< INSN_CONFIG_SET_COUNTER_MODE bits
  std::uint32_t clock = NI_GPCT_TIMEBASE_1_CLOCK_SRC_BITS, clock_period = 50;
  std::array<std::uint32_t, 2> gate{kDisabled, kDisabled};
  std::array<std::uint32_t, 3> other{};  ///< A, B, Z (NI_GPCT_PFI_OTHER_SELECT values)
  std::uint32_t count = 0, load_a = 0, load_b = 0;
  bool armed = false;
};

/// The AI command: its buffer (a memory file mmap can map), positions and the acquisition.
struct Stream {
  bool busy = false;  ///< a command holds the subdevice (until cancelled, or ended and read out)
  const File* owner = nullptr;
  bool started = false;  ///< acquiring (false: waiting for its INSN_INTTRIG)
  bool ended = false;    ///< the board has no more to give (its count reached, or an overrun)
  int error = 0;         ///< EPIPE: the buffer overflowed
  comedi_cmd cmd{};
  std::vector<wire::DaqChannelSpec> channels;
  std::uint32_t id = 0;
  std::uint64_t scans_total = 0, scans_fetched = 0;
  std::int64_t t0 = 0, period = 0;
  std::uint64_t write_count = 0, read_count = 0;  ///< bytes, since the command began
};

struct Buffer {
  int fd = -1;
  std::uint8_t* data = nullptr;
  unsigned size = 0, max = kMaxBufferBytes;
  /// The program's mappings of it (address, length): a buffer mapped cannot change its size.
  std::vector<std::pair<std::uintptr_t, std::size_t>> maps;
};

/// Mappings of comedi buffers the program holds, in all devices (munmap looks only if any).
std::atomic<long> g_maps{0};

}  // namespace

class Device {
 public:
  Device(Runtime& rt, std::string board, int minor)
      : rt_(rt), board_(std::move(board)), minor_(minor) {
    for (int c = 0; c < 2; ++c)
      for (int k = 0; k < 3; ++k)
        counters_[c].other[k] =
            pfi_select(protocol::pci6221::kDefaultCounterPfi[static_cast<std::size_t>(c)]
                                                            [static_cast<std::size_t>(k)]);
    for (std::size_t i = 0; i < kSubdevs; ++i)
      if (kSubdevices[i].cmd) buffers_[i].size = kDefaultBufferBytes;
  }
  ~Device() {
    for (Buffer& b : buffers_) {
      if (b.data != nullptr) ::syscall(SYS_munmap, b.data, static_cast<long>(b.size));
      if (b.fd >= 0) ::syscall(SYS_close, b.fd);
    }
  }
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  long ioctl(File& f, Subdevs& subdevs, unsigned long request, unsigned long arg,
             user::Memory& memory);
  long read(File& f, int read_subdev, void* buf, std::size_t count, bool nonblock,
            user::Memory& memory);
  long mmap(int subdev, void* addr, std::size_t length, int prot, int flags, off_t offset);
  void release(const File& f);
  /// The program unmapped [from, to): its mappings of buffers inside are gone.
  void unmapped(std::uintptr_t from, std::uintptr_t to);
  [[nodiscard]] int minor() const { return minor_; }
  /// A listed-only feature was used: said once per what, and recorded for the run.
  long unsupported(const std::string& what);

 private:
  wire::DaqReply daq(wire::DaqRequest q);
  wire::DaqReply daq_op(wire::DaqOp op, std::vector<wire::DaqChannelSpec> channels = {});
  long user_insn(const File& f, const comedi_insn* user, user::Memory& memory, bool list);
  long insn(const File& f, comedi_insn& in, std::vector<lsampl_t>& data);
  long insn_config(const Subdevice& s, unsigned index, const comedi_insn& in,
                   std::vector<lsampl_t>& data);
  long counter_config(int c, const comedi_insn& in, std::vector<lsampl_t>& data);
  /// Changes counter `c`'s setup with `change`; an armed counter is armed again with it, as the
  /// board's registers take it at once (a setup the model cannot count is refused, unchanged).
  template <typename F>
  void reconfigure(int c, F change) {
    Counter& counter = counters_[static_cast<std::size_t>(c)];
    const Counter saved = counter;
    change();
    if (counter.armed) {
      try {
        arm(c);
      } catch (...) {
        counter = saved;
        throw;
      }
    }
  }
  void arm(int c);
  long cmd(const File& f, unsigned long arg, user::Memory& memory, bool test);
  /// The driver's command test (0–5), or −1 for a subdevice without one.
  static int cmdtest(comedi_cmd& cmd, const Subdevice& s, const std::vector<unsigned>& chanlist,
                     unsigned buffer_bytes);
  void start_stream();
  void stop_stream();
  /// Takes what the board has acquired into the buffer. `when_due`: only if a scan is due by the
  /// program's clock (else no bridge call: a blocking read waits first). A program that looks
  /// without waiting (a non-blocking read, BUFINFO, POLL) makes a bridge call each time, so its
  /// clock moves as a spinning program's would.
  void pump(bool when_due = false);
  Buffer& buffer(int subdev);
  [[nodiscard]] unsigned subd_flags(std::size_t i, const File& f) const;

  Runtime& rt_;
  std::string board_;
  int minor_;
  /// A pthread mutex, as the DAQmx library's: in virtual time a thread waiting for it is in a
  /// scheduled wait (the holder may be in a bridge wait: INSN_WAIT).
  std::mutex mutex_;
  std::uint32_t dio_dir_ = 0, dio_out_ = 0;
  std::array<Counter, 2> counters_{};
  std::array<const File*, kSubdevs> lock_{};
  std::array<Buffer, kSubdevs> buffers_{};
  Stream ai_;
  std::set<std::string> said_;  ///< what was said once
};

// --- the engine -------------------------------------------------------------------------------

wire::DaqReply Device::daq(wire::DaqRequest q) {
  q.board = board_;
  wire::Frame frame{0, std::move(q)};
  wire::Frame reply;
  std::string error;
  if (rt_.call(frame, reply, std::chrono::milliseconds(5000), error) != 0) {
    if (said_.insert("link").second)
      say("comedi: /dev/comedi" + std::to_string(minor_) + ": " + rt_.describe() + ": " + error);
    throw Errno{EIO};
  }
  if (const auto* e = std::get_if<wire::ErrorReply>(&reply.body)) {
    say("comedi: emulator refused: " + e->message);
    throw Errno{EIO};
  }
  auto* r = std::get_if<wire::DaqReply>(&reply.body);
  if (r == nullptr) throw Errno{EIO};
  if (r->status != daq::status::kOk) {
    // The engine recorded its refusal; the program gets the kernel's errno for the case.
    const int code = r->status == daq::status::kResourceReserved           ? EBUSY
                     : r->status == daq::status::kSamplesNoLongerAvailable ? EPIPE
                     : r->status == daq::status::kMemoryFull               ? ENOMEM
                                                                           : EINVAL;
    if (code != EPIPE)
      say("comedi: /dev/comedi" + std::to_string(minor_) + " (" + board_ + "): " + r->message);
    throw Errno{code};
  }
  return std::move(*r);
}

wire::DaqReply Device::daq_op(wire::DaqOp op, std::vector<wire::DaqChannelSpec> channels) {
  wire::DaqRequest q;
  q.op = op;
  q.channels = std::move(channels);
  return daq(std::move(q));
}

long Device::unsupported(const std::string& what) {
  const std::string detail =
      "comedi: /dev/comedi" + std::to_string(minor_) + ": " + what + " is not emulated";
  if (said_.insert(what).second) {
    say(detail + " (EOPNOTSUPP)");
    rt_.record("comedi_unsupported", std::hash<std::string>{}(what), detail);
  }
  return -EOPNOTSUPP;
}

// --- the buffer -------------------------------------------------------------------------------

Buffer& Device::buffer(int subdev) {
  Buffer& b = buffers_[static_cast<std::size_t>(subdev)];
  if (b.data == nullptr || b.fd < 0) {
    const int fd = static_cast<int>(::syscall(SYS_memfd_create, "hil-comedi-buffer", MFD_CLOEXEC));
    if (fd < 0) throw Errno{ENOMEM};
    // The pages are taken now (fallocate), as the kernel allocates a buffer when it is sized: a
    // machine short of memory says ENOMEM here, never SIGBUS when the data comes.
    if (::syscall(SYS_ftruncate, long{fd}, static_cast<long>(b.size)) != 0 ||
        ::syscall(SYS_fallocate, long{fd}, 0L, 0L, static_cast<long>(b.size)) != 0) {
      ::syscall(SYS_close, fd);
      throw Errno{ENOMEM};
    }
    // (every argument a long: syscall() reads six of them)
    void* p = reinterpret_cast<void*>(::syscall(SYS_mmap, nullptr, static_cast<long>(b.size),
                                                long{PROT_READ | PROT_WRITE}, long{MAP_SHARED},
                                                long{fd}, 0L));
    if (p == MAP_FAILED) {
      ::syscall(SYS_close, fd);
      throw Errno{ENOMEM};
    }
    b.fd = fd;
    b.data = static_cast<std::uint8_t*>(p);
  }
  return b;
}

// --- the AI command ---------------------------------------------------------------------------

int Device::cmdtest(comedi_cmd& c, const Subdevice& s, const std::vector<unsigned>& chanlist,
                    unsigned buffer_bytes) {
  // The driver's own test of each subdevice (ni_ai_cmdtest, ni_ao_cmdtest, ni_cdio_cmdtest,
  // ni_tio_cmdtest), so a program probing what a subdevice can do learns what the board says.
  int err = 0;
  auto source = [&](unsigned& src, unsigned allowed) {
    const unsigned orig = src;
    src &= allowed;
    if (src == 0 || src != orig) err = 1;
  };
  // Step 1: the trigger sources.
  switch (s.role) {
    case Role::kAi:
      source(c.start_src, TRIG_NOW | TRIG_INT | TRIG_EXT);
      source(c.scan_begin_src, TRIG_TIMER | TRIG_EXT);
      source(c.convert_src, TRIG_TIMER | TRIG_EXT);
      source(c.scan_end_src, TRIG_COUNT);
      source(c.stop_src, TRIG_COUNT | TRIG_NONE);
      break;
    case Role::kAo:
      source(c.start_src, TRIG_INT | TRIG_EXT);
      source(c.scan_begin_src, TRIG_TIMER | TRIG_EXT);
      source(c.convert_src, TRIG_NOW);
      source(c.scan_end_src, TRIG_COUNT);
      source(c.stop_src, TRIG_COUNT | TRIG_NONE);
      break;
    case Role::kDio:
      source(c.start_src, TRIG_INT);
      source(c.scan_begin_src, TRIG_EXT);
      source(c.convert_src, TRIG_NOW);
      source(c.scan_end_src, TRIG_COUNT);
      source(c.stop_src, TRIG_NONE);
      break;
    case Role::kCounter:
      source(c.start_src, TRIG_NOW | TRIG_INT | TRIG_OTHER | TRIG_EXT);
      source(c.scan_begin_src, TRIG_FOLLOW | TRIG_EXT | TRIG_OTHER);
      source(c.convert_src, TRIG_NOW | TRIG_EXT | TRIG_OTHER);
      source(c.scan_end_src, TRIG_COUNT);
      source(c.stop_src, TRIG_NONE);
      break;
    default:
      return -1;
  }
  if (err != 0) return 1;
  // Step 2: one source each; a counter converts on its scan or scans as it converts.
  for (unsigned src : {c.start_src, c.scan_begin_src, c.convert_src, c.scan_end_src, c.stop_src})
    if ((src & (src - 1)) != 0) return 2;
  if (s.role == Role::kCounter && c.convert_src != TRIG_NOW && c.scan_begin_src != TRIG_FOLLOW)
    return 2;
  // Step 3: the arguments.
  auto at_least = [&](unsigned& arg, unsigned min) {
    if (arg < min) arg = min, err = 3;
  };
  auto at_most = [&](unsigned& arg, unsigned max) {
    if (arg > max) arg = max, err = 3;
  };
  auto exactly = [&](unsigned& arg, unsigned v) {
    if (arg != v) arg = v, err = 3;
  };
  if (c.start_src != TRIG_EXT) exactly(c.start_arg, 0);
  exactly(c.scan_end_arg, c.chanlist_len);
  switch (s.role) {
    case Role::kAi:
      if (c.scan_begin_src == TRIG_TIMER) {
        at_least(c.scan_begin_arg, kAiSpeedNs * c.chanlist_len);
        at_most(c.scan_begin_arg, kTimebaseNs * 0xFFFFFFu);
      }
      if (c.convert_src == TRIG_TIMER) {
        at_least(c.convert_arg, kAiSpeedNs);
        at_most(c.convert_arg, kTimebaseNs * 0xFFFFu);
      }
      if (c.stop_src == TRIG_COUNT) {
        at_least(c.stop_arg, 1);
        at_most(c.stop_arg, 0x1000000);
      } else {
        exactly(c.stop_arg, 0);
      }
      break;
    case Role::kAo:
      if (c.scan_begin_src == TRIG_TIMER) {
        at_least(c.scan_begin_arg, kAoSpeedNs);
        at_most(c.scan_begin_arg, kTimebaseNs * 0xFFFFFFu);
      }
      exactly(c.convert_arg, 0);
      at_most(c.stop_arg, 0xFFFFFF);
      break;
    case Role::kDio: {
      // The sample clock's source: a routing value (6 bits, NI_M_CDO_MODE_SAMPLE_SRC_MASK in the
      // driver) and CR_INVERT; anything else in the argument is an error (ni_cdio_cmdtest).
      constexpr unsigned kSampleSrc = CR_PACK_FLAGS(0x3F, 0, 0, CR_INVERT);
      if ((c.scan_begin_arg & ~kSampleSrc) != 0) err = 3;
      exactly(c.convert_arg, 0);
      const unsigned scan_bytes = (c.scan_end_arg + 31) / 32 * 4;
      if (scan_bytes != 0) at_most(c.stop_arg, buffer_bytes / scan_bytes);
      break;
    }
    default:  // a counter
      if (c.scan_begin_src != TRIG_EXT) exactly(c.scan_begin_arg, 0);
      if (c.convert_src != TRIG_EXT) exactly(c.convert_arg, 0);
      exactly(c.stop_arg, 0);
      break;
  }
  if (err != 0) return 3;
  // Step 4: timer arguments on the 20 MHz timebase, rounded as the flags ask.
  auto round = [&](unsigned& arg) {
    const unsigned down = arg / kTimebaseNs * kTimebaseNs;
    unsigned v = down;
    switch (c.flags & CMDF_ROUND_MASK) {
      case CMDF_ROUND_UP:
        v = down == arg ? arg : down + kTimebaseNs;
        break;
      case CMDF_ROUND_DOWN:
        break;
      default:
        v = arg - down >= kTimebaseNs / 2 ? down + kTimebaseNs : down;
        break;
    }
    if (v != arg) arg = v, err = 4;
  };
  if (s.role == Role::kAi || s.role == Role::kAo) {
    if (c.scan_begin_src == TRIG_TIMER) round(c.scan_begin_arg);
    if (c.convert_src == TRIG_TIMER) round(c.convert_arg);
    if (c.scan_begin_src == TRIG_TIMER && c.convert_src == TRIG_TIMER &&
        c.scan_begin_arg < c.convert_arg * c.scan_end_arg)
      c.scan_begin_arg = c.convert_arg * c.scan_end_arg, err = 4;
  }
  if (err != 0) return 4;
  // Step 5: the DIO's channel list is its lines in order.
  if (s.role == Role::kDio)
    for (std::size_t i = 0; i < chanlist.size(); ++i)
      if (chan_of(chanlist[i]) != i) return 5;
  return 0;
}

long Device::cmd(const File& f, unsigned long arg, user::Memory& memory, bool test) {
  comedi_cmd c{};
  auto* user_cmd = reinterpret_cast<comedi_cmd*>(arg);
  if (!memory.read(&c, user_cmd, sizeof c)) return -EFAULT;
  if (c.subdev >= kSubdevs) return -ENODEV;
  const Subdevice& s = kSubdevices[c.subdev];
  if (s.role == Role::kUnused || !s.cmd) return -EIO;
  // The direction of a subdevice that streams one way only (the core's __comedi_get_user_cmd).
  if ((s.flags & SDF_CMD_READ) == 0) c.flags |= CMDF_WRITE;
  if ((s.flags & SDF_CMD_WRITE) == 0) c.flags &= ~CMDF_WRITE;
  const std::string what =
      "subdevice " + std::to_string(c.subdev) + " (" + std::string(s.name) + ")";
  if (!test) {
    if (lock_[c.subdev] != nullptr && lock_[c.subdev] != &f) return -EACCES;
    if (s.role == Role::kAi && ai_.busy) return -EBUSY;
  }
  if (c.chanlist_len > s.len_chanlist) return -EINVAL;
  if (!test && c.chanlist_len < 1) return -EINVAL;
  std::vector<unsigned> chanlist(c.chanlist_len);
  if (c.chanlist != nullptr && c.chanlist_len > 0) {
    if (!memory.read(chanlist.data(), c.chanlist, chanlist.size() * sizeof(unsigned)))
      return -EFAULT;
    for (unsigned spec : chanlist)
      if (chan_of(spec) >= s.n_chan || range_of(spec) >= range_count(s.range)) return -EINVAL;
  } else if (!test) {
    return -EFAULT;
  }
  if (c.chanlist == nullptr || c.chanlist_len == 0) chanlist.clear();
  const int r = cmdtest(c, s, chanlist, buffers_[c.subdev].size);
  if (r < 0) return -EIO;
  if (test || r != 0 || (c.flags & CMDF_BOGUS) != 0) {
    if (!test) c.data = nullptr;  // (do_cmd_ioctl's copy back)
    if (!memory.write(user_cmd, &c, sizeof c)) return -EFAULT;
    return test ? r : -EAGAIN;  // a bogus command is tested, never started
  }
  if (s.role != Role::kAi)
    return unsupported("an asynchronous command on " + what + " (only the AI's are)");
  if (c.start_src == TRIG_EXT || c.scan_begin_src == TRIG_EXT || c.convert_src == TRIG_EXT)
    return unsupported("an external trigger (TRIG_EXT) in a command on " + what);
  for (unsigned spec : chanlist)
    if (aref_of(spec) == AREF_OTHER) return unsupported("AREF_OTHER on " + what);
  ai_ = Stream{};
  ai_.cmd = c;
  for (unsigned spec : chanlist) ai_.channels.push_back(ai_spec(spec));
  ai_.scans_total = c.stop_src == TRIG_COUNT ? c.stop_arg : 0;
  ai_.period = c.scan_begin_arg;
  ai_.busy = true;
  ai_.owner = &f;
  if (c.start_src == TRIG_NOW) {
    try {
      start_stream();
    } catch (...) {
      ai_ = Stream{};
      throw;
    }
  }
  return 0;
}

void Device::start_stream() {
  const unsigned scan_bytes = static_cast<unsigned>(ai_.channels.size() * sizeof(sampl_t));
  wire::DaqRequest q;
  q.op = wire::DaqOp::kStartClock;
  q.period_ns = static_cast<std::uint64_t>(ai_.period);
  q.count = ai_.scans_total;
  // Continuous: the board's buffer holds what the comedi buffer holds (it overflows alike).
  q.buffer = ai_.scans_total == 0 ? buffer(kReadSubdevice).size / scan_bytes : 0;
  q.channels = ai_.channels;
  ai_.id = daq(std::move(q)).id;
  ai_.t0 = rt_.monotonic_ns();
  ai_.started = true;
}

void Device::stop_stream() {
  if (ai_.started) {  // (a finite acquisition that ended still holds the AI's timing)
    try {
      wire::DaqRequest q;
      q.op = wire::DaqOp::kStopClock;
      q.id = ai_.id;
      daq(std::move(q));
    } catch (const Errno&) {
      // (the engine is gone: nothing runs there any more)
    }
  }
  ai_ = Stream{};
}

void Device::pump(bool when_due) {
  if (!ai_.busy || !ai_.started || ai_.ended) return;
  // (the board's first scan comes a period after the start)
  if (when_due &&
      rt_.monotonic_ns() < ai_.t0 + static_cast<std::int64_t>(ai_.scans_fetched + 1) * ai_.period)
    return;
  Buffer& b = buffer(kReadSubdevice);
  const std::size_t width = ai_.channels.size();
  const std::uint64_t scan_bytes = width * sizeof(sampl_t);
  const std::uint64_t free = b.size - (ai_.write_count - ai_.read_count);
  std::uint64_t room = free / scan_bytes;
  if (ai_.scans_total != 0) room = std::min(room, ai_.scans_total - ai_.scans_fetched);
  if (room == 0) return;
  wire::DaqRequest q;
  q.op = wire::DaqOp::kFetch;
  q.id = ai_.id;
  q.count = room;
  wire::DaqReply r;
  try {
    r = daq(std::move(q));
  } catch (const Errno& e) {
    ai_.ended = true;
    ai_.error = e.code == EPIPE ? EPIPE : EIO;
    if (e.code == EPIPE)
      say("comedi: /dev/comedi" + std::to_string(minor_) +
          ": the AI buffer overflowed (the program read too slowly); the command stopped");
    return;
  }
  const std::size_t scans = r.values.size() / width;
  for (std::size_t i = 0; i < scans * width; ++i) {
    const auto v = static_cast<sampl_t>(unsigned_of(r.values[i]));
    const std::uint64_t at = (ai_.write_count + i * sizeof v) % b.size;
    std::memcpy(b.data + at, &v, sizeof v);
  }
  ai_.write_count += scans * scan_bytes;
  ai_.scans_fetched += scans;
  if ((ai_.scans_total != 0 && ai_.scans_fetched >= ai_.scans_total) || r.done != 0)
    ai_.ended = true;
}

// --- read() and mmap() ------------------------------------------------------------------------

long Device::read(File& f, int read_subdev, void* buf, std::size_t count, bool nonblock,
                  user::Memory& memory) {
  std::unique_lock lock(mutex_);
  if (count == 0) return 0;
  // (the core's comedi_read: a file reads the command it started, else EINVAL; no other
  // subdevice than the AI streams here)
  if (read_subdev != kReadSubdevice || !ai_.busy || ai_.owner != &f) return -EINVAL;
  for (;;) {
    pump(!nonblock);
    const std::uint64_t avail = ai_.write_count - ai_.read_count;
    if (avail > 0) {
      Buffer& b = buffer(kReadSubdevice);
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(avail, count));
      std::size_t done = 0;
      while (done < n) {
        const std::uint64_t at = (ai_.read_count + done) % b.size;
        const std::size_t part = std::min<std::size_t>(n - done, b.size - at);
        if (!memory.write(static_cast<std::uint8_t*>(buf) + done, b.data + at, part))
          return done == 0 ? -EFAULT : static_cast<long>(done);
        done += part;
      }
      ai_.read_count += n;
      return static_cast<long>(n);
    }
    if (ai_.ended) {
      const int error = ai_.error;
      stop_stream();
      return error != 0 ? -error : 0;
    }
    if (nonblock) return -EAGAIN;
    // Until the next scan is due (in wall time in steps of 0.1 to 10 ms: the engine's clock may
    // run apart from ours).
    const std::int64_t now = rt_.monotonic_ns();
    std::int64_t due = now + 10'000'000;
    if (ai_.started)
      due = std::clamp<std::int64_t>(
          ai_.t0 + static_cast<std::int64_t>(ai_.scans_fetched + 1) * ai_.period,
          now + (rt_.virtual_time() ? 1 : 100'000), due);
    lock.unlock();
    // A signal ends the wait with EINTR (the core's -ERESTARTSYS: the C library restarts the
    // read only for an SA_RESTART handler, and the preload's read is the program's call).
    if (rt_.wait_interruptible(due) == EINTR) return -EINTR;
    lock.lock();
    if (!ai_.busy || ai_.owner != &f) return 0;  // cancelled meanwhile
  }
}

long Device::mmap(int subdev, void* addr, std::size_t length, int prot, int flags, off_t offset) {
  std::lock_guard lock(mutex_);
  if (subdev < 0 || !kSubdevices[static_cast<std::size_t>(subdev)].cmd) return -EINVAL;
  if (offset != 0) return -EINVAL;
  Buffer& b = buffer(subdev);
  // The mapping is whole pages (the kernel rounds the length up before the driver sees it).
  const auto page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
  if (length == 0) return -EINVAL;
  const std::size_t whole = (length + page - 1) / page * page;
  if (whole > b.size) return -EFAULT;
  const long p = ::syscall(SYS_mmap, addr, static_cast<long>(length), long{prot},
                           long{flags & ~MAP_ANONYMOUS}, long{b.fd}, 0L);
  if (p != -1) {
    b.maps.emplace_back(static_cast<std::uintptr_t>(p), whole);
    ++g_maps;
  }
  return p == -1 ? -errno : p;
}

void Device::unmapped(std::uintptr_t from, std::uintptr_t to) {
  std::lock_guard lock(mutex_);
  for (Buffer& b : buffers_)
    std::erase_if(b.maps, [&](const auto& m) {
      // (a mapping partly unmapped stays counted: part of it is still the buffer)
      const bool gone = m.first >= from && m.first + m.second <= to;
      if (gone) --g_maps;
      return gone;
    });
}

void Device::release(const File& f) {
  std::lock_guard lock(mutex_);
  if (ai_.busy && ai_.owner == &f) stop_stream();
  for (const File*& l : lock_)
    if (l == &f) l = nullptr;
}

// --- ioctl ------------------------------------------------------------------------------------

unsigned Device::subd_flags(std::size_t i, const File& f) const {
  const Subdevice& s = kSubdevices[i];
  unsigned flags = s.flags | (s.cmd ? SDF_CMD : 0u);
  if (s.role == Role::kAi && ai_.busy) {
    flags |= SDF_BUSY;
    if (ai_.owner == &f) flags |= SDF_BUSY_OWNER;
    if (ai_.started && !ai_.ended) flags |= SDF_RUNNING;
  }
  if (lock_[i] != nullptr) flags |= SDF_LOCKED | (lock_[i] == &f ? SDF_LOCK_OWNER : 0u);
  return flags;
}

long Device::ioctl(File& f, Subdevs& subdevs, unsigned long request, unsigned long arg,
                   user::Memory& memory) {
  std::lock_guard lock(mutex_);
  void* p = reinterpret_cast<void*>(arg);
  switch (request) {
    case COMEDI_DEVINFO: {
      comedi_devinfo d{};
      d.version_code = kVersionCode;
      d.n_subdevs = kSubdevs;
      std::strncpy(d.driver_name, kDriverName, COMEDI_NAMELEN - 1);
      std::strncpy(d.board_name, kBoardName, COMEDI_NAMELEN - 1);
      d.read_subdevice = subdevs.read;
      d.write_subdevice = subdevs.write;
      return memory.write(p, &d, sizeof d) ? 0 : -EFAULT;
    }
    case COMEDI_SUBDINFO: {
      std::array<comedi_subdinfo, kSubdevs> all{};
      for (std::size_t i = 0; i < kSubdevs; ++i) {
        const Subdevice& s = kSubdevices[i];
        comedi_subdinfo& u = all[i];
        u.type = s.type;
        // (the core's quirk: an unused subdevice's insn_bits is NULL, not insn_inval)
        u.insn_bits_support = COMEDI_SUPPORTED;
        if (s.role == Role::kUnused) continue;
        u.n_chan = s.n_chan;
        u.subd_flags = subd_flags(i, f);
        u.timer_type = 5;  // nanoseconds
        u.len_chanlist = std::max(s.len_chanlist, 1u);
        u.maxdata = s.maxdata;
        u.range_type = static_cast<unsigned>(i << 24) | range_count(s.range);
        u.insn_bits_support = s.insn_bits ? COMEDI_SUPPORTED : COMEDI_UNSUPPORTED;
      }
      return memory.write(p, all.data(), sizeof all) ? 0 : -EFAULT;
    }
    case COMEDI_CHANINFO: {
      comedi_chaninfo c{};
      if (!memory.read(&c, p, sizeof c)) return -EFAULT;
      if (c.subdev >= kSubdevs) return -EINVAL;
      // No subdevice of this board has per-channel maxdata, flags or ranges: a list asked for is
      // one it does not have.
      if (c.maxdata_list != nullptr || c.flaglist != nullptr || c.rangelist != nullptr)
        return -EINVAL;
      return 0;
    }
    case COMEDI_RANGEINFO: {
      comedi_rangeinfo r{};
      if (!memory.read(&r, p, sizeof r)) return -EFAULT;
      const unsigned subdev = (r.range_type >> 24) & 0xF;
      if (subdev >= kSubdevs) return -EINVAL;
      const Subdevice& s = kSubdevices[subdev];
      const unsigned n = range_count(s.range);
      if (n == 0 || RANGE_LENGTH(r.range_type) != n) return -EINVAL;
      std::vector<comedi_krange> rows;
      auto add = [&](const KRange& k) { rows.push_back({k.min, k.max, k.flags}); };
      switch (s.range) {
        case RangeTable::kAi622x:
          for (const KRange& k : kAi622xRanges) add(k);
          break;
        case RangeTable::kBip10:
          add(kBip10Range);
          break;
        case RangeTable::kDigital:
          add(kDigitalRange);
          break;
        default:
          add(kUnknownRange);
          break;
      }
      return memory.write(r.range_ptr, rows.data(), rows.size() * sizeof(comedi_krange)) ? 0
                                                                                         : -EFAULT;
    }
    case COMEDI_LOCK:
    case COMEDI_UNLOCK: {
      // (do_lock_ioctl / do_unlock_ioctl: a busy subdevice, or one locked at all, is EBUSY to
      // lock; a busy one EBUSY to unlock, another file's lock EACCES)
      if (arg >= kSubdevs) return -EINVAL;
      const bool busy = kSubdevices[arg].role == Role::kAi && ai_.busy;
      if (busy) return -EBUSY;
      if (request == COMEDI_LOCK) {
        if (lock_[arg] != nullptr) return -EBUSY;
        lock_[arg] = &f;
      } else {
        if (lock_[arg] != nullptr && lock_[arg] != &f) return -EACCES;
        lock_[arg] = nullptr;
      }
      return 0;
    }
    case COMEDI_CANCEL: {
      if (arg >= kSubdevs || !kSubdevices[arg].cmd) return -EINVAL;
      if (kSubdevices[arg].role != Role::kAi || !ai_.busy) return 0;
      if (lock_[arg] != nullptr && lock_[arg] != &f) return -EACCES;
      if (ai_.owner != &f) return -EBUSY;
      stop_stream();
      return 0;
    }
    case COMEDI_CMD:
    case COMEDI_CMDTEST:
      return cmd(f, arg, memory, request == COMEDI_CMDTEST);
    case COMEDI_INSN:
      return user_insn(f, static_cast<const comedi_insn*>(p), memory, false);
    case COMEDI_INSNLIST: {
      comedi_insnlist list{};
      if (!memory.read(&list, p, sizeof list)) return -EFAULT;
      unsigned i = 0;
      for (; i < list.n_insns; ++i)
        if (const long r = user_insn(f, list.insns + i, memory, true); r < 0) return r;
      return static_cast<long>(i);
    }
    case COMEDI_BUFCONFIG: {
      comedi_bufconfig bc{};
      if (!memory.read(&bc, p, sizeof bc)) return -EFAULT;
      if (bc.subdevice >= kSubdevs) return -EINVAL;
      if (!kSubdevices[bc.subdevice].cmd) {
        bc.maximum_size = bc.size = 0;
        return memory.write(p, &bc, sizeof bc) ? 0 : -EFAULT;
      }
      Buffer& b = buffers_[bc.subdevice];
      const auto page = static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
      auto pages = [&](unsigned v) { return (std::uint64_t{v} + page - 1) / page * page; };
      if (bc.maximum_size != 0) {
        if (::geteuid() != 0) return -EPERM;
        // (what the board model can hold: a larger buffer is memory the "kernel" has not got)
        if (pages(bc.maximum_size) > kBufferLimitBytes) return -ENOMEM;
        b.max = static_cast<unsigned>(pages(bc.maximum_size));
      }
      if (bc.size != 0) {
        // (resize_async_buffer: not while a command runs, nor while the program maps it)
        const bool busy = kSubdevices[bc.subdevice].role == Role::kAi && ai_.busy;
        if (busy || !b.maps.empty()) return -EBUSY;
        if (pages(bc.size) > b.max) return -EPERM;
        const auto size = static_cast<unsigned>(pages(bc.size));
        if (size != b.size) {
          if (b.data != nullptr) ::syscall(SYS_munmap, b.data, static_cast<long>(b.size));
          if (b.fd >= 0) ::syscall(SYS_close, b.fd);
          b.data = nullptr;
          b.fd = -1;
          b.size = size;
        }
      }
      bc.maximum_size = b.max;
      bc.size = b.size;
      return memory.write(p, &bc, sizeof bc) ? 0 : -EFAULT;
    }
    case COMEDI_BUFINFO: {
      comedi_bufinfo bi{};
      if (!memory.read(&bi, p, sizeof bi)) return -EFAULT;
      if (bi.subdevice >= kSubdevs) return -EINVAL;
      // (do_bufinfo_ioctl: only the file whose command holds the subdevice)
      const bool ai = kSubdevices[bi.subdevice].role == Role::kAi;
      if (!kSubdevices[bi.subdevice].cmd || !ai || !ai_.busy || ai_.owner != &f) return -EINVAL;
      pump();
      const std::uint64_t avail = ai_.write_count - ai_.read_count;
      bi.bytes_read = static_cast<unsigned>(std::min<std::uint64_t>(bi.bytes_read, avail));
      ai_.read_count += bi.bytes_read;
      bi.bytes_written = 0;
      const unsigned size = buffers_[bi.subdevice].size;
      bi.buf_write_count = static_cast<unsigned>(ai_.write_count);
      bi.buf_read_count = static_cast<unsigned>(ai_.read_count);
      bi.buf_write_ptr = static_cast<unsigned>(ai_.write_count % size);
      bi.buf_read_ptr = static_cast<unsigned>(ai_.read_count % size);
      const bool done = ai_.ended && ai_.write_count == ai_.read_count;
      if (!memory.write(p, &bi, sizeof bi)) return -EFAULT;
      if (done) stop_stream();
      return 0;
    }
    case COMEDI_POLL: {
      if (arg >= kSubdevs) return -EINVAL;
      if (kSubdevices[arg].role != Role::kAi || !ai_.busy) return 0;
      if (ai_.owner != &f) return -EACCES;
      pump();
      return static_cast<long>(ai_.write_count - ai_.read_count);
    }
    case COMEDI_SETRSUBD:
    case COMEDI_SETWSUBD: {
      if (arg >= kSubdevs) return -EINVAL;
      const unsigned want = request == COMEDI_SETRSUBD ? SDF_CMD_READ : SDF_CMD_WRITE;
      if ((kSubdevices[arg].flags & want) == 0) return -EINVAL;
      if (ai_.busy && ai_.owner == &f) return -EBUSY;
      (request == COMEDI_SETRSUBD ? subdevs.read : subdevs.write) = static_cast<int>(arg);
      return 0;
    }
    case COMEDI_DEVCONFIG:
      return ::geteuid() != 0 ? -EPERM : -EBUSY;  // attached; an emulated board stays attached
    default:
      return -ENOTTY;
  }
}

// --- instructions -----------------------------------------------------------------------------

long Device::user_insn(const File& f, const comedi_insn* user, user::Memory& memory, bool list) {
  // The instruction and its data copied in (for the instructions that write) and back out (for
  // those that read), as the core's do_insn_ioctl and do_insnlist_ioctl do. Too many samples:
  // the list refuses (EINVAL), a lone instruction is cut to the most it takes.
  comedi_insn in{};
  if (!memory.read(&in, user, sizeof in)) return -EFAULT;
  if (in.n > kMaxSamples) {
    if (list) return -EINVAL;
    in.n = kMaxSamples;
  }
  std::vector<lsampl_t> data(in.n);
  if ((in.insn & INSN_MASK_WRITE) != 0 && in.n > 0 &&
      !memory.read(data.data(), in.data, in.n * sizeof(lsampl_t)))
    return -EFAULT;
  const long r = insn(f, in, data);
  if (r < 0) return r;
  if ((in.insn & INSN_MASK_READ) != 0 && in.n > 0 &&
      !memory.write(in.data, data.data(), in.n * sizeof(lsampl_t)))
    return -EFAULT;
  return r;
}

long Device::insn(const File& f, comedi_insn& in, std::vector<lsampl_t>& data) {
  // Instructions of the comedi core itself.
  switch (in.insn) {
    case INSN_GTOD: {
      if (in.n != 2) return -EINVAL;
      timespec t{};
      ::clock_gettime(CLOCK_REALTIME, &t);  // the run's clock (interposed in virtual time)
      data[0] = static_cast<lsampl_t>(t.tv_sec);
      data[1] = static_cast<lsampl_t>(t.tv_nsec / 1000);
      return 2;
    }
    case INSN_WAIT:
      if (in.n != 1 || data[0] >= 100000) return -EINVAL;
      rt_.wait_until_monotonic(rt_.monotonic_ns() + data[0]);
      return 1;
    case INSN_INTTRIG:
      if (in.n != 1 || in.subdev >= kSubdevs || !kSubdevices[in.subdev].cmd) return -EINVAL;
      if (kSubdevices[in.subdev].role != Role::kAi || !ai_.busy || ai_.started) return -EAGAIN;
      if (data[0] != ai_.cmd.start_arg) return -EINVAL;
      start_stream();
      return 1;
    default:
      break;
  }
  if (in.subdev >= kSubdevs) return -EINVAL;
  const Subdevice& s = kSubdevices[in.subdev];
  if (s.role == Role::kUnused) return -EIO;
  if (chan_of(in.chanspec) >= s.n_chan || range_of(in.chanspec) >= range_count(s.range))
    return -EINVAL;
  if (lock_[in.subdev] != nullptr && lock_[in.subdev] != &f) return -EACCES;
  if (s.role == Role::kAi && ai_.busy) return -EBUSY;
  const unsigned chan = chan_of(in.chanspec);
  // The M Series' calibration PWM and serial port are driven by INSN_CONFIG only (their
  // insn_read and insn_write are the core's insn_inval).
  const bool config_only = s.type == COMEDI_SUBD_CALIB || s.type == COMEDI_SUBD_SERIAL;
  switch (in.insn) {
    case INSN_READ:
      if (config_only) return -EINVAL;
      break;
    case INSN_WRITE:
      if ((s.flags & SDF_WRITABLE) == 0 || config_only) return -EINVAL;
      for (lsampl_t v : data)
        if (v > s.maxdata) return -EINVAL;
      break;
    case INSN_BITS:
      if (in.n != 2 || !s.insn_bits) return -EINVAL;
      break;
    case INSN_CONFIG:
      if (in.n < 1) return -EINVAL;
      return insn_config(s, in.subdev, in, data);
    default:
      return -EINVAL;
  }
  if (in.n == 0) return 0;
  const std::string what =
      std::string("subdevice ") + std::to_string(in.subdev) + " (" + s.name + ")";
  switch (s.role) {
    case Role::kAi: {
      if (aref_of(in.chanspec) == AREF_OTHER) return unsupported("AREF_OTHER on " + what);
      const wire::DaqChannelSpec ch = ai_spec(in.chanspec);
      // n conversions, one after another (up to 255 in one request).
      for (std::size_t done = 0; done < in.n;) {
        const std::size_t k = std::min<std::size_t>(kPerRequest, in.n - done);
        const auto r = daq_op(wire::DaqOp::kSample, std::vector<wire::DaqChannelSpec>(k, ch));
        if (r.values.size() != k) return -EIO;
        for (std::size_t i = 0; i < k; ++i) data[done + i] = unsigned_of(r.values[i]);
        done += k;
      }
      return in.n;
    }
    case Role::kAo: {
      wire::DaqChannelSpec ch;
      ch.kind = daq::ChannelKind::kAo;
      ch.index = static_cast<std::uint8_t>(chan);
      if (in.insn == INSN_READ) {  // the last value written (the driver's readback)
        const auto r = daq_op(wire::DaqOp::kSample, {ch});
        if (r.values.empty()) return -EIO;
        std::fill(data.begin(), data.end(), unsigned_of(r.values[0]));
        return in.n;
      }
      std::vector<wire::DaqChannelSpec> writes;
      for (lsampl_t v : data) {
        ch.value = static_cast<std::uint32_t>(static_cast<std::int32_t>(v) - 32768);
        writes.push_back(ch);
        if (writes.size() == kPerRequest) {
          daq_op(wire::DaqOp::kWrite, writes);
          writes.clear();
        }
      }
      if (!writes.empty()) daq_op(wire::DaqOp::kWrite, writes);
      return in.n;
    }
    case Role::kDio: {
      wire::DaqChannelSpec port;
      port.kind = daq::ChannelKind::kDio;
      // INSN_BITS counts its mask and bits from the chanspec's channel (the core shifts them for
      // a subdevice of at most 32 channels, and the lines read back down again).
      const unsigned shift = in.insn == INSN_BITS ? chan : 0;
      if (in.insn == INSN_BITS || in.insn == INSN_WRITE) {
        const std::uint32_t mask = in.insn == INSN_BITS ? data[0] << shift : 1u << chan;
        const std::uint32_t bits = in.insn == INSN_BITS ? data[1] << shift : data[in.n - 1] << chan;
        if ((mask & 0xFF) != 0) {
          dio_out_ = (dio_out_ & ~mask) | (bits & mask);
          dio_out_ &= 0xFF;
          port.value = dio_out_;
          daq_op(wire::DaqOp::kWrite, {port});
        }
        if (in.insn == INSN_WRITE) return in.n;
      }
      const auto r = daq_op(wire::DaqOp::kSample, {port});
      if (r.values.empty()) return -EIO;
      if (in.insn == INSN_BITS) {
        data[1] = (r.values[0] & 0xFF) >> shift;
        return 2;
      }
      std::fill(data.begin(), data.end(), (r.values[0] >> chan) & 1u);
      return in.n;
    }
    case Role::kCounter: {
      Counter& c = counters_[static_cast<std::size_t>(s.counter)];
      if (in.insn == INSN_READ) {
        lsampl_t v = chan == 1 ? c.load_a : c.load_b;
        if (chan == 0) {
          wire::DaqChannelSpec ch;
          ch.kind = daq::ChannelKind::kCounter;
          ch.index = static_cast<std::uint8_t>(s.counter);
          const auto r = daq_op(wire::DaqOp::kSample, {ch});
          if (r.values.empty()) return -EIO;
          v = c.armed ? r.values[0] : c.count;
        }
        std::fill(data.begin(), data.end(), v);
        return in.n;
      }
      const lsampl_t v = data[in.n - 1];
      if (chan == 0) {
        c.count = v;  // loaded into the counter now (armed or not)
        if (c.armed) arm(s.counter);
      } else if (chan == 1) {
        c.load_a = v;
      } else {
        c.load_b = v;
      }
      return in.n;
    }
    default:
      return unsupported((in.insn == INSN_READ    ? "INSN_READ on "
                          : in.insn == INSN_WRITE ? "INSN_WRITE on "
                                                  : "INSN_BITS on ") +
                         what);
  }
}

long Device::insn_config(const Subdevice& s, unsigned index, const comedi_insn& in,
                         std::vector<lsampl_t>& data) {
  // The comedi core's length check for each configuration id (check_insn_config_length).
  const unsigned id = data[0];
  unsigned need = 0;
  switch (id) {
    case INSN_CONFIG_DIO_INPUT:
    case INSN_CONFIG_DIO_OUTPUT:
    case INSN_CONFIG_DISARM:
    case INSN_CONFIG_RESET:
      need = 1;
      break;
    case INSN_CONFIG_DIO_QUERY:
    case INSN_CONFIG_ARM:
    case INSN_CONFIG_SET_COUNTER_MODE:
      need = 2;
      break;
    case INSN_CONFIG_GET_COUNTER_STATUS:
    case INSN_CONFIG_SET_GATE_SRC:
    case INSN_CONFIG_GET_GATE_SRC:
    case INSN_CONFIG_SET_CLOCK_SRC:
    case INSN_CONFIG_GET_CLOCK_SRC:
    case INSN_CONFIG_SET_OTHER_SRC:
      need = 3;
      break;
    default:
      break;
  }
  const std::string what = "INSN_CONFIG " + std::to_string(id) + " on subdevice " +
                           std::to_string(index) + " (" + s.name + ")";
  if (need != 0 && in.n != need) return -EINVAL;
  switch (s.role) {
    case Role::kDio: {
      const std::uint32_t bit = 1u << chan_of(in.chanspec);
      if (id == INSN_CONFIG_DIO_QUERY) {
        data[1] = (dio_dir_ & bit) != 0 ? COMEDI_OUTPUT : COMEDI_INPUT;
        return in.n;
      }
      if (id != INSN_CONFIG_DIO_INPUT && id != INSN_CONFIG_DIO_OUTPUT) return -EINVAL;
      dio_dir_ = id == INSN_CONFIG_DIO_OUTPUT ? dio_dir_ | bit : dio_dir_ & ~bit;
      wire::DaqChannelSpec port;
      port.kind = daq::ChannelKind::kDio;
      port.value = dio_dir_;
      daq_op(wire::DaqOp::kSetDio, {port});
      return in.n;
    }
    case Role::kCounter:
      if (need == 0) return -EINVAL;
      return counter_config(s.counter, in, data);
    case Role::kListed:
      return need == 0 ? -EINVAL : unsupported(what);
    default:
      return -EINVAL;
  }
}

long Device::counter_config(int index, const comedi_insn& in, std::vector<lsampl_t>& data) {
  Counter& c = counters_[static_cast<std::size_t>(index)];
  wire::DaqChannelSpec ch;
  ch.kind = daq::ChannelKind::kCounter;
  ch.index = static_cast<std::uint8_t>(index);
  switch (data[0]) {
    case INSN_CONFIG_RESET:  // count reset and disarmed; the mode, sources and loads stay
      if (c.armed) daq_op(wire::DaqOp::kDisarmCounter, {ch});
      c.armed = false;
      c.count = 0;
      return in.n;
    case INSN_CONFIG_SET_COUNTER_MODE: {
      // What the board model counts: the counting mode, the index and the direction. A bit of
      // anything else (gate modes, stopping, disarming or loading at terminal count, reload
      // sources, the output) would be a setting the count silently ignores.
      constexpr std::uint32_t kModelled = NI_GPCT_COUNTING_MODE_MASK | NI_GPCT_INDEX_PHASE_MASK |
                                          NI_GPCT_INDEX_ENABLE_BIT |
                                          NI_GPCT_COUNTING_DIRECTION_MASK;
      if ((data[1] & ~kModelled) != 0)
        return unsupported("counter mode bits 0x" + hex(data[1] & ~kModelled) + " on GPCT" +
                           std::to_string(index) + " (gate modes, terminal count, reload, output)");
      reconfigure(index, [&] { c.mode = data[1]; });
      return in.n;
    }
    case INSN_CONFIG_SET_GATE_SRC:
    case INSN_CONFIG_GET_GATE_SRC:
      if (data[1] > 1) return -EINVAL;
      if (data[0] == INSN_CONFIG_GET_GATE_SRC) {
        data[2] = c.gate[data[1]];
        return in.n;
      }
      reconfigure(index, [&] { c.gate[data[1]] = data[2]; });
      return in.n;
    case INSN_CONFIG_SET_OTHER_SRC:
      if (data[1] > NI_GPCT_SOURCE_ENCODER_Z) return -EINVAL;
      if (data[2] != NI_GPCT_DISABLED_OTHER_SELECT && !pfi_of_select(data[2])) return -EINVAL;
      reconfigure(index, [&] { c.other[data[1]] = data[2]; });
      return in.n;
    case INSN_CONFIG_SET_CLOCK_SRC:
      reconfigure(index, [&] {
        c.clock = data[1];
        c.clock_period = data[2];
      });
      return in.n;
    case INSN_CONFIG_GET_CLOCK_SRC:
      data[1] = c.clock;
      data[2] = c.clock_period;
      return in.n;
    case INSN_CONFIG_ARM:
      if (data[1] != NI_GPCT_ARM_IMMEDIATE)
        return unsupported("arming GPCT" + std::to_string(index) + " on a hardware trigger (" +
                           std::to_string(data[1]) + ")");
      arm(index);
      return in.n;
    case INSN_CONFIG_DISARM:
      if (c.armed) daq_op(wire::DaqOp::kDisarmCounter, {ch});
      c.armed = false;
      return in.n;
    case INSN_CONFIG_GET_COUNTER_STATUS:
      data[1] = c.armed ? COMEDI_COUNTER_ARMED | COMEDI_COUNTER_COUNTING : 0u;
      data[2] = COMEDI_COUNTER_ARMED | COMEDI_COUNTER_COUNTING | COMEDI_COUNTER_TERMINAL_COUNT;
      return in.n;
    default:
      return -EINVAL;
  }
}

/// The counter's setup as the board model's: the mode bits decoded, its inputs on their PFI lines.
void Device::arm(int index) {
  Counter& c = counters_[static_cast<std::size_t>(index)];
  const std::string name = "GPCT" + std::to_string(index);
  for (std::uint32_t g : c.gate)
    if (g != kDisabled)
      throw Errno{static_cast<int>(-unsupported("a gate on " + name + " (gating)"))};
  wire::DaqCounterSetup setup;
  const std::uint32_t counting = c.mode & NI_GPCT_COUNTING_MODE_MASK;
  const std::uint32_t direction = c.mode & NI_GPCT_COUNTING_DIRECTION_MASK;
  switch (counting) {
    case NI_GPCT_COUNTING_MODE_QUADRATURE_X1_BITS:
      setup.mode = daq::CounterMode::kX1;
      break;
    case NI_GPCT_COUNTING_MODE_QUADRATURE_X2_BITS:
      setup.mode = daq::CounterMode::kX2;
      break;
    case NI_GPCT_COUNTING_MODE_QUADRATURE_X4_BITS:
      setup.mode = daq::CounterMode::kX4;
      break;
    case NI_GPCT_COUNTING_MODE_TWO_PULSE_BITS:
      setup.mode = daq::CounterMode::kTwoPulse;
      break;
    case NI_GPCT_COUNTING_MODE_NORMAL_BITS:
      setup.mode = daq::CounterMode::kCountEdges;
      break;
    default:
      throw Errno{static_cast<int>(
          -unsupported("counting mode " + std::to_string(counting >> 16) + " on " + name))};
  }
  auto pfi = [&](int k) -> std::uint8_t {
    const auto p = pfi_of_select(c.other[static_cast<std::size_t>(k)]);
    return p ? *p
             : protocol::pci6221::kDefaultCounterPfi[static_cast<std::size_t>(index)]
                                                    [static_cast<std::size_t>(k)];
  };
  setup.a_pfi = pfi(NI_GPCT_SOURCE_ENCODER_A);
  setup.b_pfi = pfi(NI_GPCT_SOURCE_ENCODER_B);
  setup.z_pfi = pfi(NI_GPCT_SOURCE_ENCODER_Z);
  if (setup.mode == daq::CounterMode::kCountEdges) {
    // The edges counted are the clock source's: a PFI line (NI_GPCT_PFI_CLOCK_SRC_BITS).
    const std::uint32_t select = c.clock & NI_GPCT_CLOCK_SRC_SELECT_MASK;
    if (select < NI_GPCT_PFI_CLOCK_SRC_BITS(0) || select > NI_GPCT_PFI_CLOCK_SRC_BITS(15))
      throw Errno{static_cast<int>(-unsupported("counting an internal timebase on " + name))};
    setup.a_pfi = static_cast<std::uint8_t>(select - NI_GPCT_PFI_CLOCK_SRC_BITS(0));
    setup.falling = (c.clock & NI_GPCT_INVERT_CLOCK_SRC_BIT) != 0 ? 1 : 0;
    if (direction == NI_GPCT_COUNTING_DIRECTION_UP_BITS)
      setup.direction = daq::CountDirection::kUp;
    else if (direction == NI_GPCT_COUNTING_DIRECTION_DOWN_BITS)
      setup.direction = daq::CountDirection::kDown;
    else if (direction == NI_GPCT_COUNTING_DIRECTION_HW_UP_DOWN_BITS)
      setup.direction = daq::CountDirection::kExternal;
    else
      throw Errno{static_cast<int>(-unsupported("counting direction by gate on " + name))};
  }
  if ((c.mode & NI_GPCT_INDEX_ENABLE_BIT) != 0) {
    setup.z_enable = 1;
    switch (c.mode & NI_GPCT_INDEX_PHASE_MASK) {
      case NI_GPCT_INDEX_PHASE_LOW_A_LOW_B_BITS:
        setup.z_phase = daq::IndexPhase::kALowBLow;
        break;
      case NI_GPCT_INDEX_PHASE_LOW_A_HIGH_B_BITS:
        setup.z_phase = daq::IndexPhase::kALowBHigh;
        break;
      case NI_GPCT_INDEX_PHASE_HIGH_A_LOW_B_BITS:
        setup.z_phase = daq::IndexPhase::kAHighBLow;
        break;
      default:
        setup.z_phase = daq::IndexPhase::kAHighBHigh;
        break;
    }
    setup.z_value = c.load_a;  // the index reloads the counter from load register A
  }
  setup.initial = c.count;
  wire::DaqRequest q;
  q.op = wire::DaqOp::kArmCounter;
  wire::DaqChannelSpec ch;
  ch.kind = daq::ChannelKind::kCounter;
  ch.index = static_cast<std::uint8_t>(index);
  q.channels = {ch};
  q.counter = setup;
  daq(std::move(q));
  c.armed = true;
}

// --- File -------------------------------------------------------------------------------------

namespace {
struct Registry {
  real::Mutex mutex;
  std::map<int, std::shared_ptr<Device>> devices;
};
Registry& registry() {
  static auto* r = new Registry;  // (leaked: used at exit)
  return *r;
}
}  // namespace

std::shared_ptr<Device> device(Runtime& runtime, const std::string& board, int minor) {
  Registry& r = registry();
  std::lock_guard lock(r.mutex);
  auto& d = r.devices[minor];
  if (!d) d = make_device(runtime, board, minor);
  return d;
}

void unmapped(const void* addr, std::size_t length) {
  if (g_maps.load(std::memory_order_relaxed) == 0 || length == 0) return;
  // (munmap takes whole pages: the length rounded up)
  const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
  const auto from = reinterpret_cast<std::uintptr_t>(addr);
  const std::uintptr_t to = (from + length + page - 1) / page * page;
  Registry& r = registry();
  std::lock_guard lock(r.mutex);
  for (auto& [minor, d] : r.devices) d->unmapped(from, to);
}

std::shared_ptr<Device> make_device(Runtime& runtime, const std::string& board, int minor) {
  return std::make_shared<Device>(runtime, board, minor);
}

File::File(std::shared_ptr<Device> device) : device_(std::move(device)) {}

File::~File() {
  try {
    device_->release(*this);
  } catch (...) {
    // (a release never fails the close)
  }
}

int File::minor() const { return device_->minor(); }

long File::ioctl(unsigned long request, unsigned long arg, user::Memory& memory) {
  try {
    // The kernel's cmd is 32 bits: comedilib passes its numbers through an int, so a request
    // with bit 31 set (every _IOR) arrives sign-extended.
    return device_->ioctl(*this, subdevs_, static_cast<unsigned int>(request), arg, memory);
  } catch (const Errno& e) {
    return -e.code;
  }
}

long File::read(void* buf, std::size_t count, bool nonblock, user::Memory& memory) {
  try {
    return device_->read(*this, subdevs_.read, buf, count, nonblock, memory);
  } catch (const Errno& e) {
    return -e.code;
  }
}

long File::write(std::size_t count) {
  // (comedi_write: the file's own output command, else EINVAL; none streams here, COMEDI_CMD of
  // the AO and DIO is refused)
  return count == 0 ? 0 : -EINVAL;
}

long File::mmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset) {
  (void)fd;
  try {
    const int subdev = (prot & PROT_WRITE) != 0 ? subdevs_.write : subdevs_.read;
    return device_->mmap(subdev, addr, length, prot, flags, offset);
  } catch (const Errno& e) {
    return -e.code;
  }
}

}  // namespace hil::bridge::comedi
