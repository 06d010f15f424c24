// SPDX-License-Identifier: MIT
#include "emulator/devices/mpu9150.hpp"

#include "emulator/random.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

namespace hil::emulator {

using namespace mpu9150;

namespace {
// §2.3: sensitivity per full-scale setting.
constexpr std::array<double, 4> kAccelLsbPerG{16384.0, 8192.0, 4096.0, 2048.0};
constexpr std::array<double, 4> kGyroLsbPerDps{131.0, 65.5, 32.8, 16.4};
// §2.3 LP_WAKE_CTRL, rev 4.2 values (§5 #7).
constexpr std::array<double, 4> kLpWakeHz{1.25, 5.0, 20.0, 40.0};
// §2.3 DLPF_CFG table: bandwidth [Hz] and group delay [ms], accel and gyro (7 is reserved: as 0).
constexpr std::array<double, 8> kAccelBandwidthHz{260, 184, 94, 44, 21, 10, 5, 260};
constexpr std::array<double, 8> kAccelDelayMs{0.0, 2.0, 3.0, 4.9, 8.5, 13.8, 19.0, 0.0};
constexpr std::array<double, 8> kGyroBandwidthHz{256, 188, 98, 42, 20, 10, 5, 256};
constexpr std::array<double, 8> kGyroDelayMs{0.98, 1.9, 2.8, 4.8, 8.3, 13.4, 18.6, 0.98};
constexpr SimTime kAccelPeriod = std::chrono::milliseconds(1);  // the accelerometer outputs at 1 kHz

/// One-pole coefficient giving `delay_s` of DC group delay per stage at sample period `t_s`:
/// y += α (x − y) delays by (1 − α)/α samples.
double stage_alpha(double delay_s, double t_s) { return delay_s <= 0.0 ? 1.0 : 1.0 / (1.0 + delay_s / t_s); }

// Self-test (RM-MPU-6000A-00 rev 4.x, [R]): factory-trim codes and the response formulas.
constexpr std::array<int, 3> kGyroTest{13, 15, 14};    // XG_TEST, YG_TEST, ZG_TEST (5 bits)
constexpr std::array<int, 3> kAccelTest{19, 20, 22};   // XA_TEST, YA_TEST, ZA_TEST (5 bits)
constexpr double kSelfTestGain = 1.03;  // this part's response: 3 % above its factory trim
/// Gyro self-test response at ±250 °/s, LSB: 25 × 131 × 1.046^(G − 1), negated for Y.
double gyro_self_test_lsb(int axis, int code) {
  if (code == 0) return 0.0;
  return (axis == 1 ? -1.0 : 1.0) * 25.0 * 131.0 * std::pow(1.046, code - 1);
}
/// Accel self-test response at ±8 g, LSB: 4096 × 0.34 × (0.92/0.34)^((A − 1)/30).
double accel_self_test_lsb(int code) {
  if (code == 0) return 0.0;
  return 4096.0 * 0.34 * std::pow(0.92 / 0.34, (code - 1) / 30.0);
}

std::int16_t saturate16(double v) {
  return static_cast<std::int16_t>(std::clamp(std::lround(v), -32768L, 32767L));
}
}  // namespace

Mpu9150::Mpu9150(Mpu9150Options options, Ak8975Options mag_options, EventSink& events, std::string name)
    : options_(options), events_(events), name_(name), mag_(mag_options, events, name + ".mag"),
      rng_(options.seed) {
  aux_.attach(ak8975::kAddress, mag_);  // the AK8975 always sits on the auxiliary bus
  reset();
}

Mpu9150::~Mpu9150() {
  if (bus_ != nullptr && mag_visible_) bus_->detach(ak8975::kAddress);
}

void Mpu9150::attach_to(I2cBus& bus, std::uint8_t address) {
  bus.attach(address, *this);
  bus_ = &bus;
  update_magnetometer_visibility();
}

void Mpu9150::apply_trims() {
  if (!options_.factory_trims) return;
  // Factory trims survive DEVICE_RESET on real parts; plausible values (RM §3, docs/references/devices.md §5 #12).
  const std::array<std::pair<std::uint8_t, std::uint8_t>, 9> trims{{
      {0x00, 0x04}, {0x01, 0x7E}, {0x02, 0x0A},  // XG/YG/ZG_OFFS_TC
      {0x06, 0xFA}, {0x07, 0x4C}, {0x08, 0x05}, {0x09, 0x9E}, {0x0A, 0x06}, {0x0B, 0x3C}}};  // XA..ZA_OFFS
  for (const auto& [reg, value] : trims) registers_.store(reg, value);
  for (int a = 0; a < 3; ++a) {
    registers_.store(static_cast<std::uint8_t>(0x0D + a),
                     static_cast<std::uint8_t>(((kAccelTest[a] >> 2) << 5) | kGyroTest[a]));
  }
  registers_.store(0x10, static_cast<std::uint8_t>(((kAccelTest[0] & 3) << 4) | ((kAccelTest[1] & 3) << 2) |
                                                   (kAccelTest[2] & 3)));
}

void Mpu9150::reset() {
  registers_.reset();
  apply_trims();
  pointer_.reset();
  internal_.fill(0);
  latched_.fill(0);
  sampling_ = false;
  fifo_head_ = fifo_count_ = 0;
  fifo_last_ = 0;
  fifo_count_latched_ = 0;
  sample_index_ = 0;
  gyro_ticks_ = 0;
  filters_primed_ = false;
  update_magnetometer_visibility();
}

bool Mpu9150::asleep() const { return kSleep.get(registers_.value(kPwrMgmt1)) != 0; }

double Mpu9150::sample_rate_hz() const {
  const std::uint8_t pwr1 = registers_.value(kPwrMgmt1);
  if (kSleep.get(pwr1) != 0 || kClkSel.get(pwr1) == 7) return 0.0;
  if (kCycle.get(pwr1) != 0) return kLpWakeHz[kLpWakeCtrl.get(registers_.value(kPwrMgmt2))];
  // Sample rate = gyro output rate / (1 + SMPLRT_DIV); 8 kHz with DLPF_CFG 0 or 7, else 1 kHz.
  const std::uint8_t dlpf = kDlpfCfg.get(registers_.value(kConfig));
  const double gyro_rate = (dlpf == 0 || dlpf == 7) ? 8000.0 : 1000.0;
  return gyro_rate / (1.0 + registers_.value(kSmplrtDiv));
}

SimTime Mpu9150::sample_period() const {
  const double hz = sample_rate_hz();
  return SimTime(static_cast<std::int64_t>(std::llround(1e9 / hz)));
}

void Mpu9150::advance(SimTime now) {
  const std::uint8_t pwr1 = registers_.value(kPwrMgmt1);
  const bool running = kSleep.get(pwr1) == 0 && kClkSel.get(pwr1) != 7;
  const bool cycle = kCycle.get(pwr1) != 0;
  if (cycle != cycle_mode_) {
    sampling_ = false;  // the other mode's clock restarts from now: no catch-up samples
    cycle_mode_ = cycle;
  }
  if (!running) {
    sampling_ = false;
    filters_primed_ = false;
  } else if (cycle) {
    // CYCLE: wake at the LP_WAKE_CTRL rate for one accelerometer sample.
    if (!sampling_) {
      sampling_ = true;
      next_sample_ = now_ + sample_period();
    }
    while (next_sample_ <= now) {
      now_ = next_sample_;
      filters_primed_ = false;
      internal_tick(true);
      take_sample();
      next_sample_ += sample_period();
    }
  } else {
    // Internal ticks at the gyro output rate (8 kHz with DLPF_CFG 0/7, else 1 kHz); the
    // accelerometer updates at 1 kHz; every 1 + SMPLRT_DIV gyro ticks make one sample.
    const std::uint8_t dlpf = kDlpfCfg.get(registers_.value(kConfig));
    const SimTime tick = (dlpf == 0 || dlpf == 7) ? SimTime(125'000) : SimTime(1'000'000);
    if (!sampling_) {
      sampling_ = true;
      gyro_ticks_ = 0;
      next_tick_ = now_ + tick;
      next_accel_tick_ = now_ + kAccelPeriod;
    }
    while (next_tick_ <= now) {
      now_ = next_tick_;
      const bool accel_tick = next_accel_tick_ <= now_;
      if (accel_tick) next_accel_tick_ += kAccelPeriod;
      internal_tick(accel_tick);
      if (++gyro_ticks_ >= 1u + registers_.value(kSmplrtDiv)) {
        gyro_ticks_ = 0;
        take_sample();
      }
      next_tick_ += tick;
    }
  }
  now_ = std::max(now_, now);
  mag_.advance(now);
}

double Mpu9150::gaussian() { return standard_normal(rng_); }

void Mpu9150::internal_tick(bool accel_tick) {
  // Physical values after sensitivity, cross-axis and offset errors, in g and °/s.
  const double k = 180.0 / std::numbers::pi;
  const std::array<double, 3> a{inputs_.specific_force_mps2.x / kStandardGravity,
                                inputs_.specific_force_mps2.y / kStandardGravity,
                                inputs_.specific_force_mps2.z / kStandardGravity};
  const std::array<double, 3> g{inputs_.angular_rate_radps.x * k, inputs_.angular_rate_radps.y * k,
                                inputs_.angular_rate_radps.z * k};
  const double c = options_.cross_axis_pct / 100.0;
  std::array<double, 6> x{};
  for (int i = 0; i < 3; ++i) {
    const double a_cross = c * (a[(i + 1) % 3] + a[(i + 2) % 3]);
    const double g_cross = c * (g[(i + 1) % 3] + g[(i + 2) % 3]);
    x[i] = (a[i] + a_cross) * (1.0 + options_.accel_sensitivity_error_pct[i] / 100.0) +
           options_.accel_offset_mg[i] / 1000.0;
    x[3 + i] = (g[i] + g_cross) * (1.0 + options_.gyro_sensitivity_error_pct[i] / 100.0) + options_.gyro_offset_dps[i];
  }
  // Self-test adds the part's response (defined at ±250 °/s and ±8 g) while the ST bits are set.
  const std::uint8_t gyro_cfg = registers_.value(kGyroConfig), accel_cfg = registers_.value(kAccelConfig);
  for (int i = 0; i < 3; ++i) {
    if ((gyro_cfg >> (7 - i)) & 1) x[3 + i] += kSelfTestGain * gyro_self_test_lsb(i, kGyroTest[i]) / 131.0;
    if ((accel_cfg >> (7 - i)) & 1) x[i] += kSelfTestGain * accel_self_test_lsb(kAccelTest[i]) / 4096.0;
  }
  const std::uint8_t dlpf = kDlpfCfg.get(registers_.value(kConfig));
  const double gyro_t = (dlpf == 0 || dlpf == 7) ? 1.25e-4 : 1e-3;
  const double a_alpha = options_.dlpf ? stage_alpha(kAccelDelayMs[dlpf] * 1e-3 / 2.0, 1e-3) : 1.0;
  const double g_alpha = options_.dlpf ? stage_alpha(kGyroDelayMs[dlpf] * 1e-3 / 2.0, gyro_t) : 1.0;
  for (int i = 0; i < 6; ++i) {
    auto& f = filter_[i];
    if (!filters_primed_) f = {x[i], x[i]};
    if (i < 3 && !accel_tick && filters_primed_) continue;
    const double alpha = i < 3 ? a_alpha : g_alpha;
    f[0] += alpha * (x[i] - f[0]);
    f[1] += alpha * (f[0] - f[1]);
  }
  filters_primed_ = true;
}

void Mpu9150::take_sample() {
  const std::uint8_t pwr1 = registers_.value(kPwrMgmt1), pwr2 = registers_.value(kPwrMgmt2);
  const std::uint8_t dlpf = kDlpfCfg.get(registers_.value(kConfig));
  const double a_lsb = kAccelLsbPerG[kAfsSel.get(registers_.value(kAccelConfig))];
  const double g_lsb = kGyroLsbPerDps[kFsSel.get(registers_.value(kGyroConfig))];
  const bool cycle = kCycle.get(pwr1) != 0;  // accel-only wake-ups
  // White noise at the sample: density × √(bandwidth of the DLPF setting) (PS §6.1-6.2).
  const double a_sigma = options_.noise ? options_.accel_noise_ug_per_rthz * 1e-6 * std::sqrt(kAccelBandwidthHz[dlpf]) : 0.0;
  const double g_sigma = options_.noise ? options_.gyro_noise_dps_per_rthz * std::sqrt(kGyroBandwidthHz[dlpf]) : 0.0;
  std::array<double, 7> values{};
  for (int i = 0; i < 3; ++i) {
    const bool a_standby = (pwr2 >> (5 - i)) & 1, g_standby = (pwr2 >> (2 - i)) & 1;  // STBY_xA, STBY_xG
    values[i] = a_standby ? 0.0 : (filter_[i][1] + a_sigma * gaussian()) * a_lsb;
    values[4 + i] = (g_standby || cycle) ? 0.0 : (filter_[3 + i][1] + g_sigma * gaussian()) * g_lsb;
  }
  // §2.6: T[°C] = TEMP_OUT / 340 + 36.53.
  values[3] = (inputs_.die_temperature_c - 36.53) * 340.0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i == 3 && kTempDis.get(pwr1) != 0) continue;  // temperature sensor off: holds its value
    const auto word = static_cast<std::uint16_t>(saturate16(values[i]));
    internal_[2 * i] = static_cast<std::uint8_t>(word >> 8);  // big-endian
    internal_[2 * i + 1] = static_cast<std::uint8_t>(word);
  }
  mag_.advance(now_);  // the aux master sees the magnetometer as it is at this sample
  run_aux_master();
  fifo_append_sample();
  ++sample_index_;
  // DATA_RDY_INT is set once per sample. It is set whether or not DATA_RDY_EN routes it to the
  // INT pin ([R]: the register map describes the enable as gating the interrupt).
  registers_.store(kIntStatus, kDataRdyInt.set(registers_.value(kIntStatus), 1));
}

void Mpu9150::latch_outputs() {
  // §2.4: the user-facing copy is refreshed only while the interface is idle, so a burst read
  // that starts here sees one sample from its first byte to its last.
  latched_ = internal_;
}

Ack Mpu9150::on_start(Direction direction) {
  if (direction == Direction::kWrite) {
    pointer_.begin_write();
  } else {
    latch_outputs();
  }
  return Ack::kAck;
}

Ack Mpu9150::on_write(std::uint8_t byte) {
  if (pointer_.take_address(byte)) return Ack::kAck;
  const std::uint8_t reg = pointer_.address();
  if (reg != kFifoRw) pointer_.advance();
  const std::uint8_t old = registers_.value(reg);
  switch (registers_.host_write(reg, byte)) {
    case WriteOutcome::kWritten:
      on_register_write(reg, old, registers_.value(reg));
      break;
    case WriteOutcome::kReadOnly:
      events_.emit(name_, "write_read_only",
                   fmt::format("write 0x{:02x} to {} ignored", byte, registers_.name(reg)));
      break;
    case WriteOutcome::kUnmapped:
      events_.emit(name_, "write_unmapped", fmt::format("write 0x{:02x} to reg 0x{:02x} ignored", byte, reg));
      break;
  }
  return Ack::kAck;
}

std::uint8_t Mpu9150::on_read() {
  const std::uint8_t reg = pointer_.address();
  // §2.1: the pointer auto-increments except at FIFO_R_W, where reads keep popping the FIFO.
  if (reg != kFifoRw) pointer_.advance();
  const bool rd_clear_any = kIntRdClear.get(registers_.value(kIntPinCfg)) != 0;
  std::uint8_t value = 0;
  if (reg >= kAccelXoutH && reg <= kGyroZoutL) {
    // Asleep, the data registers read 0 (§2.5, [R]).
    value = asleep() ? 0 : latched_[reg - kAccelXoutH];
  } else if (reg == kFifoCountH) {
    // §2.7: reading the high byte latches the count so the pair is coherent.
    fifo_count_latched_ = static_cast<std::uint16_t>(fifo_count_);
    value = static_cast<std::uint8_t>(fifo_count_latched_ >> 8);
  } else if (reg == kFifoCountL) {
    value = static_cast<std::uint8_t>(fifo_count_latched_);
  } else if (reg == kFifoRw) {
    value = fifo_pop();
  } else {
    value = registers_.host_read(reg);
  }
  // INT_STATUS clears when read; with INT_RD_CLEAR = 1, any read clears it.
  if (reg == kIntStatus || rd_clear_any) registers_.store(kIntStatus, 0);
  return value;
}

void Mpu9150::on_register_write(std::uint8_t address, std::uint8_t old_value, std::uint8_t new_value) {
  switch (address) {
    case kPwrMgmt1:
      if (kDeviceReset.get(new_value) != 0) {
        // DEVICE_RESET returns every register to its reset value (asleep again) and clears itself.
        const std::uint8_t pointer = pointer_.address();
        reset();
        pointer_.set(pointer);
        events_.emit(name_, "device_reset", "PWR_MGMT_1.DEVICE_RESET");
        return;
      }
      if (kSleep.get(old_value) != kSleep.get(new_value)) {
        events_.emit(name_, kSleep.get(new_value) != 0 ? "sleep" : "wake", "PWR_MGMT_1.SLEEP");
      }
      break;
    case kUserCtrl:
      if (kFifoReset.get(new_value) != 0) fifo_head_ = fifo_count_ = 0;
      // FIFO_RESET, I2C_MST_RESET, SIG_COND_RESET and DMP_RESET clear themselves.
      registers_.store(kUserCtrl, kUserCtrlResets.set(new_value, 0));
      update_magnetometer_visibility();
      break;
    case kIntPinCfg:
      update_magnetometer_visibility();
      break;
    case kFifoRw: {
      const std::uint8_t b = new_value;  // host writes go into the FIFO
      fifo_push(&b, 1);
      break;
    }
    case kSignalPathReset:
      // Resets the analog and digital signal paths; the sensor registers keep their values.
      registers_.store(kSignalPathReset, 0);
      break;
    default:
      break;
  }
}

void Mpu9150::fifo_push(const std::uint8_t* data, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    if (fifo_count_ == kFifoSize) {
      // §2.7: when full, new data replace the oldest and FIFO_OFLOW_INT is set.
      fifo_head_ = (fifo_head_ + 1) % kFifoSize;
      --fifo_count_;
      registers_.store(kIntStatus, registers_.value(kIntStatus) | kFifoOflowInt);
    }
    fifo_[(fifo_head_ + fifo_count_) % kFifoSize] = data[i];
    ++fifo_count_;
  }
}

std::uint8_t Mpu9150::fifo_pop() {
  if (fifo_count_ == 0) return fifo_last_;  // empty: the last byte again, nothing popped
  fifo_last_ = fifo_[fifo_head_];
  fifo_head_ = (fifo_head_ + 1) % kFifoSize;
  --fifo_count_;
  return fifo_last_;
}

void Mpu9150::fifo_append_sample() {
  if (kFifoEnable.get(registers_.value(kUserCtrl)) == 0) return;
  const std::uint8_t en = registers_.value(kFifoEn);
  // §2.7: enabled sources in ascending register order.
  if (en & 0x08) fifo_push(&internal_[0], 6);   // ACCEL X, Y, Z
  if (en & 0x80) fifo_push(&internal_[6], 2);   // TEMP
  if (en & 0x40) fifo_push(&internal_[8], 2);   // GYRO X
  if (en & 0x20) fifo_push(&internal_[10], 2);  // GYRO Y
  if (en & 0x10) fifo_push(&internal_[12], 2);  // GYRO Z
  // External sensor data, packed in slave order as in EXT_SENS_DATA.
  std::size_t offset = 0;
  for (int slv = 0; slv < 4; ++slv) {
    const std::uint8_t ctrl = registers_.value(static_cast<std::uint8_t>(kI2cSlv0Addr + 3 * slv + 2));
    const std::uint8_t addr = registers_.value(static_cast<std::uint8_t>(kI2cSlv0Addr + 3 * slv));
    if ((ctrl & kSlvEn) == 0 || (addr & 0x80) == 0) continue;
    const std::size_t len = std::min<std::size_t>(ctrl & 0x0F, 24 - std::min<std::size_t>(offset, 24));
    const bool to_fifo = slv < 3 ? (en & (1u << slv)) != 0 : kSlv3FifoEn.get(registers_.value(kI2cMstCtrl)) != 0;
    for (std::size_t i = 0; i < len && to_fifo; ++i) {
      const std::uint8_t b = registers_.value(static_cast<std::uint8_t>(kExtSensData00 + offset + i));
      fifo_push(&b, 1);
    }
    offset += len;
  }
}

void Mpu9150::run_aux_master() {
  if (kI2cMstEn.get(registers_.value(kUserCtrl)) == 0) return;
  const std::uint8_t delay_ctrl = registers_.value(kI2cMstDelayCtrl);
  const std::uint8_t slv4_ctrl = registers_.value(kI2cSlv4Ctrl);
  // Slaves with their delay enabled run every (1 + I2C_MST_DLY) samples.
  const bool delayed_turn = sample_index_ % (1u + (slv4_ctrl & 0x1F)) == 0;
  std::uint8_t status = registers_.value(kI2cMstStatus) & static_cast<std::uint8_t>(~0x0F);
  std::size_t offset = 0;
  for (int slv = 0; slv < 4; ++slv) {
    const auto base = static_cast<std::uint8_t>(kI2cSlv0Addr + 3 * slv);
    const std::uint8_t addr = registers_.value(base), reg = registers_.value(base + 1),
                       ctrl = registers_.value(base + 2);
    const std::size_t len = ctrl & 0x0F;
    const bool read = (addr & 0x80) != 0;
    if ((ctrl & kSlvEn) == 0) continue;
    const bool runs = ((delay_ctrl >> slv) & 1) == 0 || delayed_turn;
    std::vector<protocol::I2cMessage> t;
    if ((ctrl & kSlvRegDis) == 0) t.push_back({static_cast<std::uint16_t>(addr & 0x7F), 0, {reg}});
    if (read) {
      t.push_back({static_cast<std::uint16_t>(addr & 0x7F), protocol::msg_flags::kRead, std::vector<std::uint8_t>(len)});
    } else if (t.empty()) {
      t.push_back({static_cast<std::uint16_t>(addr & 0x7F), 0, {registers_.value(static_cast<std::uint8_t>(kI2cSlv0Do + slv))}});
    } else {
      t.back().data.push_back(registers_.value(static_cast<std::uint8_t>(kI2cSlv0Do + slv)));
    }
    if (runs && !(read && len == 0)) {
      if (aux_.transfer(t).status != protocol::I2cStatus::kOk) {
        status = static_cast<std::uint8_t>(status | (1u << slv));  // I2C_SLVx_NACK
      } else if (read) {
        std::vector<std::uint8_t> d = t.back().data;
        if ((ctrl & kSlvByteSw) != 0) {
          // Swap the bytes of each word; GRP = 0 pairs words starting at even slave registers,
          // GRP = 1 at odd ones (so a read from HXL, 0x03, pairs HXL/HXH with GRP = 1).
          const bool odd_start = ((ctrl & kSlvGrp) != 0) == ((reg & 1) == 0);
          for (std::size_t i = odd_start ? 1 : 0; i + 1 < d.size(); i += 2) std::swap(d[i], d[i + 1]);
        }
        for (std::size_t i = 0; i < d.size() && offset + i < 24; ++i)
          registers_.store(static_cast<std::uint8_t>(kExtSensData00 + offset + i), d[i]);
      }
    }
    if (read) offset += len;
  }
  // Slave 4: one transfer when enabled, then DONE (and EN clears, [R]).
  if ((slv4_ctrl & kSlvEn) != 0) {
    const std::uint8_t addr = registers_.value(kI2cSlv4Addr), reg = registers_.value(kI2cSlv4Addr + 1);
    std::vector<protocol::I2cMessage> t;
    if ((slv4_ctrl & kSlvRegDis) == 0) t.push_back({static_cast<std::uint16_t>(addr & 0x7F), 0, {reg}});
    if ((addr & 0x80) != 0) t.push_back({static_cast<std::uint16_t>(addr & 0x7F), protocol::msg_flags::kRead, {0}});
    else if (t.empty()) t.push_back({static_cast<std::uint16_t>(addr & 0x7F), 0, {registers_.value(kI2cSlv4Do)}});
    else t.back().data.push_back(registers_.value(kI2cSlv4Do));
    const bool ok = aux_.transfer(t).status == protocol::I2cStatus::kOk;
    if (ok && (addr & 0x80) != 0) registers_.store(kI2cSlv4Di, t.back().data[0]);
    status = static_cast<std::uint8_t>(status | kSlv4Done | (ok ? 0 : kSlv4Nack));
    registers_.store(kI2cSlv4Ctrl, static_cast<std::uint8_t>(slv4_ctrl & ~kSlvEn));
    if ((slv4_ctrl & 0x40) != 0) registers_.store(kIntStatus, registers_.value(kIntStatus) | kI2cMstInt);
  }
  registers_.store(kI2cMstStatus, status);
}

void Mpu9150::update_magnetometer_visibility() {
  const bool visible = kI2cBypassEn.get(registers_.value(kIntPinCfg)) != 0 &&
                       kI2cMstEn.get(registers_.value(kUserCtrl)) == 0;
  if (visible == mag_visible_ || bus_ == nullptr) {
    mag_visible_ = bus_ != nullptr && visible;
    return;
  }
  if (visible) {
    if (bus_->target_at(ak8975::kAddress) != nullptr) {
      events_.emit(name_, "bypass_conflict", "0x0C already taken on the host bus");
      return;
    }
    bus_->attach(ak8975::kAddress, mag_);  // the same die, now also reachable from the host
  } else {
    bus_->detach(ak8975::kAddress);
  }
  mag_visible_ = visible;
  events_.emit(name_, visible ? "bypass_on" : "bypass_off", "AK8975 at 0x0C on the host bus");
}

}  // namespace hil::emulator
