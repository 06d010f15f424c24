// SPDX-License-Identifier: MIT
// How the kernel's comedi driver `ni_pcimio` presents a PCI-6221 (docs/references/devices.md
// §3.7; drivers/comedi/drivers/ni_pcimio.c and ni_mio_common.c, ni_E_init): the subdevice list,
// each with its type, flags, channels, maxdata and range table. The numbers are the comedi UAPI's
// (<comedi.h>, from Debian's libcomedi-dev). Facts only; what serves them is comedi_file.cpp.
#pragma once

#include <sys/ioctl.h>  // (before <comedi.h>, which uses its _IOR)

#include <comedi.h>

#include <array>
#include <cstdint>

namespace hil::bridge::comedi {

/// The range tables the PCI-6221's subdevices use (comedi's struct comedi_krange rows: min and
/// max in millionths of the unit, flags = the unit).
enum class RangeTable : std::uint8_t {
  kNone,     ///< an unused subdevice
  kAi622x,   ///< range_ni_M_ai_622x: ±10, ±5, ±1, ±0.2 V (range index = the wire's AI range)
  kBip10,    ///< range_bipolar10: the AO's only range
  kDigital,  ///< range_digital (= range_unipolar5): 0..5 V (a line)
  kUnknown,  ///< range_unknown: what the comedi core gives a subdevice without a range table
};

struct KRange {
  int min, max;
  unsigned flags;
};

inline constexpr std::array<KRange, 4> kAi622xRanges{{{-10'000'000, 10'000'000, UNIT_volt},
                                                      {-5'000'000, 5'000'000, UNIT_volt},
                                                      {-1'000'000, 1'000'000, UNIT_volt},
                                                      {-200'000, 200'000, UNIT_volt}}};
inline constexpr KRange kBip10Range{-10'000'000, 10'000'000, UNIT_volt};
inline constexpr KRange kDigitalRange{0, 5'000'000, UNIT_volt};
inline constexpr KRange kUnknownRange{0, 1'000'000, UNIT_none};

/// What a subdevice is to the bridge: the real thing emulated, or listed only.
enum class Role : std::uint8_t {
  kUnused,
  kAi,
  kAo,
  kDio,      ///< port 0, P0.0–P0.7
  kCounter,  ///< a general-purpose counter (ctr0, ctr1)
  kListed,   ///< present as the driver lists it (calibration, EEPROM, PFI, serial, RTSI,
             ///< frequency output); its instructions are not emulated
};

struct Subdevice {
  const char* name;  ///< for messages ("AI", "GPCT0")
  Role role;
  unsigned type;   ///< COMEDI_SUBD_*
  unsigned flags;  ///< SDF_* the driver sets (SDF_CMD is added where `cmd`)
  unsigned n_chan;
  unsigned maxdata;
  RangeTable range;
  unsigned len_chanlist;
  bool insn_bits;  ///< the driver has an insn_bits handler
  bool cmd;        ///< the driver has do_cmd (asynchronous commands)
  int counter;     ///< kCounter: ctr0 or ctr1
};

/// The board's read subdevice (AI) and write subdevice (AO), as the driver sets them with an IRQ.
inline constexpr int kReadSubdevice = 0, kWriteSubdevice = 1;

/// ni_E_init's NI_NUM_SUBDEVICES entries for a PCI-6221 (reg_type ni_reg_622x, no 8255, 8 DIO
/// lines, an IRQ).
inline constexpr std::array<Subdevice, 14> kSubdevices{{
    {"AI", Role::kAi, COMEDI_SUBD_AI,
     SDF_READABLE | SDF_DIFF | SDF_GROUND | SDF_COMMON | SDF_OTHER | SDF_DITHER |
         SDF_SOFT_CALIBRATED | SDF_CMD_READ,
     16, 0xFFFF, RangeTable::kAi622x, 512, false, true, -1},
    {"AO", Role::kAo, COMEDI_SUBD_AO,
     SDF_WRITABLE | SDF_GROUND | SDF_DEGLITCH | SDF_SOFT_CALIBRATED | SDF_CMD_WRITE, 2, 0xFFFF,
     RangeTable::kBip10, 2, false, true, -1},
    {"DIO", Role::kDio, COMEDI_SUBD_DIO, SDF_READABLE | SDF_WRITABLE | SDF_LSAMPL | SDF_CMD_WRITE,
     8, 1, RangeTable::kDigital, 8, true, true, -1},
    {"8255", Role::kUnused, COMEDI_SUBD_UNUSED, 0, 0, 0, RangeTable::kNone, 0, false, false, -1},
    {"unused", Role::kUnused, COMEDI_SUBD_UNUSED, 0, 0, 0, RangeTable::kNone, 0, false, false, -1},
    {"calibration", Role::kListed, COMEDI_SUBD_CALIB, SDF_INTERNAL, 1, 0, RangeTable::kUnknown, 0,
     false, false, -1},
    {"EEPROM", Role::kListed, COMEDI_SUBD_MEMORY, SDF_READABLE | SDF_INTERNAL, 1024, 0xFF,
     RangeTable::kUnknown, 0, false, false, -1},
    {"PFI", Role::kListed, COMEDI_SUBD_DIO, SDF_READABLE | SDF_WRITABLE | SDF_INTERNAL, 16, 1,
     RangeTable::kUnknown, 0, true, false, -1},
    {"CS5529", Role::kUnused, COMEDI_SUBD_UNUSED, 0, 0, 0, RangeTable::kNone, 0, false, false, -1},
    {"serial", Role::kListed, COMEDI_SUBD_SERIAL, SDF_READABLE | SDF_WRITABLE | SDF_INTERNAL, 1,
     0xFF, RangeTable::kUnknown, 0, false, false, -1},
    {"RTSI", Role::kListed, COMEDI_SUBD_DIO, SDF_READABLE | SDF_WRITABLE | SDF_INTERNAL, 8, 1,
     RangeTable::kUnknown, 0, true, false, -1},
    {"GPCT0", Role::kCounter, COMEDI_SUBD_COUNTER,
     SDF_READABLE | SDF_WRITABLE | SDF_LSAMPL | SDF_CMD_READ, 3, 0xFFFFFFFF, RangeTable::kUnknown,
     1, false, true, 0},
    {"GPCT1", Role::kCounter, COMEDI_SUBD_COUNTER,
     SDF_READABLE | SDF_WRITABLE | SDF_LSAMPL | SDF_CMD_READ, 3, 0xFFFFFFFF, RangeTable::kUnknown,
     1, false, true, 1},
    {"frequency output", Role::kListed, COMEDI_SUBD_COUNTER, SDF_READABLE | SDF_WRITABLE, 1, 0xF,
     RangeTable::kUnknown, 0, false, false, -1},
}};

/// The number of ranges of a table (0 for none).
constexpr unsigned range_count(RangeTable t) {
  switch (t) {
    case RangeTable::kNone:
      return 0;
    case RangeTable::kAi622x:
      return kAi622xRanges.size();
    default:
      return 1;
  }
}

/// COMEDI_VERSION_CODE of the kernels this answers as (0.7.76).
inline constexpr unsigned kVersionCode = (0u << 16) | (7u << 8) | 76u;
inline constexpr const char* kDriverName = "ni_pcimio";
inline constexpr const char* kBoardName = "pci-6221";
/// The comedi character-device major (Documentation/admin-guide/devices.txt).
inline constexpr unsigned kComediMajor = 98;
/// The AI's minimum conversion time and the AO's minimum update period (ni_pcimio's ai_speed and
/// ao_speed for the 6221), and the M Series' master timebase (20 MHz: timer arguments are
/// multiples of 50 ns).
inline constexpr unsigned kAiSpeedNs = 4000, kAoSpeedNs = 1200, kTimebaseNs = 50;
/// Buffer sizes of a kernel built with the comedi defaults (CONFIG_COMEDI_DEFAULT_BUF_SIZE_KB,
/// …_MAXSIZE_KB).
inline constexpr unsigned kDefaultBufferBytes = 2048u * 1024u, kMaxBufferBytes = 20480u * 1024u;
/// The largest maximum BUFCONFIG may set: what the board model buffers (emulator's Pci6221
/// kMaxBufferBytes, 32 MiB); beyond it ENOMEM, as a kernel that cannot allocate the buffer says.
inline constexpr std::uint64_t kBufferLimitBytes = 32u << 20;

}  // namespace hil::bridge::comedi
