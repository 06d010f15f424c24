// SPDX-License-Identifier: MIT
// Faults (docs/faults.md): each kind does exactly what it says inside its window and nothing
// outside it; the errno is the adapter profile's; each fault's draws are its own; what cannot be
// applied is refused at load naming the key.
#include "emulator/faults.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "emulator/devices/pci6221.hpp"
#include "emulator/world.hpp"
#include "test_support.hpp"

namespace hil::emulator {
namespace {

using protocol::I2cMessage;
using protocol::I2cStatus;
using std::chrono::microseconds;
using std::chrono::milliseconds;

/// A bench rig: an MD25 at 0x58 and an MPU-9150 at 0x68 on bus 1 (bcm2835), plus `faults`.
std::string rig(const std::string& faults, const std::string& seed = "7") {
  return R"(
[plant]
type = "bench"
[[bus]]
number = 1
[[device]]
name = "md25"
type = "md25"
[[device]]
name = "imu"
type = "mpu9150"
[faults]
seed = )" +
         seed + "\n" + faults;
}

/// A register read through the World (where bus faults act).
struct Read {
  TransferResult result;
  std::vector<std::uint8_t> data;
};
Read read(World& w, std::uint8_t addr, std::uint8_t reg, std::size_t n = 1) {
  std::vector<I2cMessage> t{{addr, 0, {reg}},
                            {addr, protocol::msg_flags::kRead, std::vector<std::uint8_t>(n)}};
  Read r{w.transfer(1, t), {}};
  if (r.result.status == I2cStatus::kOk) r.data = t[1].data;
  return r;
}
TransferResult write(World& w, std::uint8_t addr, std::vector<std::uint8_t> bytes) {
  std::vector<I2cMessage> t{{addr, 0, std::move(bytes)}};
  return w.transfer(1, t);
}

std::string error_of(const std::string& text) {
  try {
    World w(parse_scenario(text, "f.toml"));
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "no error";
}

TEST(BusFaultTest, AnAddressNackBurstFailsExactlyInItsWindowWithTheProfilesErrno) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "imu-nack-burst"
target = "i2c-1/0x68"
kind = "nack_address"
from_s = 0.1
for_s = 0.05
)"),
                         "f.toml"));
  std::vector<FaultRecord> records;
  w.faults()->on_record([&](const FaultRecord& r) { records.push_back(r); });
  auto at = [&](double s) {
    w.advance_to(std::chrono::nanoseconds(std::llround(s * 1e9)));
    return read(w, 0x68, 0x75);  // WHO_AM_I
  };
  EXPECT_EQ(at(0.099999).data, std::vector<std::uint8_t>{0x68});
  const Read in = at(0.1);
  EXPECT_EQ(in.result.status, I2cStatus::kAddressNack);
  EXPECT_EQ(in.result.failed_message, 0u);
  EXPECT_EQ(in.result.fault, "imu-nack-burst");
  // The bcm2835 profile reports every NACK as EREMOTEIO (i2c-bcm2835's ERR flag).
  EXPECT_EQ(w.bus(1).profile().to_errno(in.result.status), EREMOTEIO);
  EXPECT_EQ(read(w, 0x58, 13).result.status, I2cStatus::kOk);  // the MD25 is not in the target
  EXPECT_EQ(at(0.149999).result.status, I2cStatus::kAddressNack);
  EXPECT_EQ(at(0.15).data, std::vector<std::uint8_t>{0x68});  // the window is [0.1, 0.15)
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].time, milliseconds(100));
  EXPECT_EQ(records[0].seq, 2u);  // the World's second transfer
  EXPECT_EQ(records[0].effect, "address NACK (EREMOTEIO) at message 1");
  EXPECT_EQ(w.faults()->count(0).applied, 2u);
}

TEST(BusFaultTest, ADataNackRefusesThatByteAndTheTargetNeverTakesIt) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "refuse-speed"
target = "i2c-1/0x58"
kind = "nack_data"
byte = 2
at_transfer = 1
)"),
                         "f.toml"));
  // MD25 register 0 (speed 1) reads 128 (stop) after reset; the first write of 200 is refused
  // at its value byte, the second is not.
  const TransferResult r = write(w, 0x58, {0x00, 200});
  EXPECT_EQ(r.status, I2cStatus::kDataNack);
  EXPECT_EQ(r.failed_bytes, 2u);
  EXPECT_EQ(read(w, 0x58, 0).data, std::vector<std::uint8_t>{128});
  EXPECT_EQ(write(w, 0x58, {0x00, 200}).status, I2cStatus::kOk);
  EXPECT_EQ(read(w, 0x58, 0).data, std::vector<std::uint8_t>{200});
  EXPECT_EQ(w.faults()->count(0).applied, 1u);
}

TEST(BusFaultTest, TimeoutAndArbitrationLostStopAtTheAddressWithTheirErrnos) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "stuck-bus"
target = "i2c-1/0x58"
kind = "timeout"
[[fault]]
name = "other-master"
target = "i2c-1/0x68"
kind = "arbitration_lost"
)"),
                         "f.toml"));
  const Read t = read(w, 0x58, 13);
  EXPECT_EQ(t.result.status, I2cStatus::kTimeout);
  EXPECT_EQ(w.bus(1).profile().to_errno(t.result.status), ETIMEDOUT);
  const Read a = read(w, 0x68, 0x75);
  EXPECT_EQ(a.result.status, I2cStatus::kArbitrationLost);
  EXPECT_EQ(w.bus(1).profile().to_errno(a.result.status), EAGAIN);  // i2c fault-codes.rst
}

TEST(BusFaultTest, ADelayHoldsTheReplyAndAUniformDelayStaysInItsBounds) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "slow-md25"
target = "i2c-1/0x58"
kind = "delay"
delay_ms = 2.5
[[fault]]
name = "jittery-imu"
target = "i2c-1/0x68"
kind = "delay"
distribution = "uniform"
delay_ms = 2
jitter_ms = 1
)"),
                         "f.toml"));
  EXPECT_EQ(read(w, 0x58, 13).result.delay_ns, 2'500'000u);
  double lo = 1e9, hi = 0, sum = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const Read r = read(w, 0x68, 0x75);
    EXPECT_EQ(r.data, std::vector<std::uint8_t>{0x68});  // late, not wrong
    const double ms = static_cast<double>(r.result.delay_ns) * 1e-6;
    lo = std::min(lo, ms);
    hi = std::max(hi, ms);
    sum += ms;
  }
  EXPECT_GE(lo, 1.0);
  EXPECT_LE(hi, 3.0);
  EXPECT_LT(lo, 1.05);  // the whole interval is used
  EXPECT_GT(hi, 2.95);
  EXPECT_NEAR(sum / n, 2.0, 0.05);  // 3 standard errors of the mean: 3 × 0.577 / √2000 = 0.039
}

TEST(BusFaultTest, AStaleReplyRepeatsTheWindowsFirstReplyToTheSameRequest) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "frozen-speed"
target = "i2c-1/0x58/0x00"
kind = "stale"
from_s = 0.1
)"),
                         "f.toml"));
  EXPECT_EQ(write(w, 0x58, {0x00, 200}).status, I2cStatus::kOk);
  EXPECT_EQ(read(w, 0x58, 0).data, std::vector<std::uint8_t>{200});
  EXPECT_EQ(write(w, 0x58, {0x00, 100}).status, I2cStatus::kOk);
  EXPECT_EQ(read(w, 0x58, 0).data, std::vector<std::uint8_t>{100});  // outside: fresh
  w.advance_to(milliseconds(100));
  EXPECT_EQ(read(w, 0x58, 0).data, std::vector<std::uint8_t>{100});  // the window's first: fresh
  EXPECT_EQ(write(w, 0x58, {0x00, 50}).status, I2cStatus::kOk);      // a write: another request
  EXPECT_EQ(read(w, 0x58, 0).data, std::vector<std::uint8_t>{100});  // stale: the register is 50
  EXPECT_EQ(read(w, 0x58, 0).data, std::vector<std::uint8_t>{100});
  EXPECT_EQ(read(w, 0x58, 13).data.size(), 1u);  // another register is not in the target
  EXPECT_EQ(w.faults()->count(0).applied, 2u);
}

TEST(BusFaultTest, BitflipAtRateOneInvertsEveryReplyBit) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "noisy-line"
target = "i2c-1/0x68/0x75"
kind = "bitflip"
bit_rate = 1.0
)"),
                         "f.toml"));
  EXPECT_EQ(read(w, 0x68, 0x75).data, std::vector<std::uint8_t>{0x97});  // ~0x68
  EXPECT_EQ(read(w, 0x68, 0x6B).data,
            std::vector<std::uint8_t>{0x40});  // PWR_MGMT_1 reset: untouched
}

// A fault is credited only where it changed the outcome (adversarial review): an address nobody
// answers at NACKs anyway, an adapter that refuses the transfer refuses it first, a write-only
// transfer has no reply to make stale, and nothing acts after the end of the run.
TEST(BusFaultTest, AFaultThatChangedNothingIsNotApplied) {
  const std::string stale_and_late = R"(
[[fault]]
name = "frozen"
target = "i2c-1/0x58/0x00"
kind = "stale"
[[fault]]
name = "at-the-end"
target = "i2c-1/0x68"
kind = "timeout"
from_s = 10.0
)";
  const std::string ten_s = "[run]\nduration_s = 10.0\n";
  World w(parse_scenario(
      rig("[[fault]]\nname = \"everything\"\ntarget = \"i2c-1\"\nkind = \"nack_address\"\n") +
          ten_s,
      "f.toml"));
  EXPECT_EQ(read(w, 0x50, 0).result.status, I2cStatus::kAddressNack);  // nobody at 0x50
  EXPECT_EQ(w.faults()->count(0).applied, 0u);
  // bcm2835 refuses more than two messages before any traffic (EOPNOTSUPP).
  std::vector<I2cMessage> four{{0x58, 0, {13}},
                               {0x58, protocol::msg_flags::kRead, {0}},
                               {0x68, 0, {0x75}},
                               {0x68, protocol::msg_flags::kRead, {0}}};
  EXPECT_EQ(w.transfer(1, four).status, I2cStatus::kUnsupported);
  EXPECT_EQ(w.faults()->count(0).applied, 0u);
  EXPECT_EQ(read(w, 0x58, 13).result.status, I2cStatus::kAddressNack);  // this one it changed
  EXPECT_EQ(w.faults()->count(0).applied, 1u);
  World quiet(parse_scenario(rig(stale_and_late) + ten_s, "f.toml"));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(write(quiet, 0x58, {0x00, 200}).status, I2cStatus::kOk);
  EXPECT_EQ(quiet.faults()->count(0).applied, 0u);  // pointer writes read nothing
  quiet.advance_to(std::chrono::seconds(10));
  EXPECT_EQ(read(quiet, 0x68, 0x75).result.status, I2cStatus::kOk);  // the run has ended
  EXPECT_EQ(quiet.faults()->count(1).applied, 0u);
}

/// The times at which fault `name` took effect over 400 reads of each device.
std::vector<std::int64_t> applications(const std::string& faults, const std::string& name,
                                       const std::string& seed = "7") {
  World w(parse_scenario(rig(faults, seed), "f.toml"));
  std::vector<std::int64_t> out;
  w.faults()->on_record([&](const FaultRecord& r) {
    if (r.fault->name == name) out.push_back(r.time.count());
  });
  for (int i = 0; i < 400; ++i) {
    w.advance_to(milliseconds(i));
    read(w, 0x58, 13);
    read(w, 0x68, 0x75);
  }
  return out;
}

TEST(FaultStreamTest, EachFaultDrawsFromItsOwnStreamSeededByTheScenario) {
  const std::string imu = R"(
[[fault]]
name = "imu-drops"
target = "i2c-1/0x68"
kind = "nack_address"
probability = 0.3
)";
  const std::string md25 = R"(
[[fault]]
name = "md25-drops"
target = "i2c-1/0x58"
kind = "nack_address"
probability = 0.5
)";
  const auto alone = applications(imu, "imu-drops");
  EXPECT_GT(alone.size(), 80u);  // 400 × 0.3 = 120 ± 9
  EXPECT_LT(alone.size(), 160u);
  EXPECT_EQ(applications(imu, "imu-drops"), alone);         // the same seed: the same
  EXPECT_EQ(applications(md25 + imu, "imu-drops"), alone);  // another fault, declared first
  EXPECT_NE(applications(imu, "imu-drops", "8"), alone);    // another seed: others
}

TEST(FaultTriggerTest, EveryNAndAtTransferCountMatchesInsideTheWindow) {
  const auto every = applications(R"(
[[fault]]
name = "third"
target = "i2c-1/0x68"
kind = "nack_address"
every_n = 3
from_s = 0.1
for_s = 0.03
)",
                                  "third");
  // Reads of 0x68 at 100..129 ms are matches 1..30: the 3rd, 6th, ... fail.
  ASSERT_EQ(every.size(), 10u);
  EXPECT_EQ(every[0], 102'000'000);
  EXPECT_EQ(every[9], 129'000'000);
}

// --- signal faults ---------------------------------------------------------------------------

/// ẋ = u, y = x, u from the PCI-6221's ao0, y to `y_to`; `options` of Dev1; then `faults`.
std::string integrator_rig(const std::string& y_to, const std::string& options,
                           const std::string& faults) {
  return test::integrator_plant() + R"(
[[device]]
name = "Dev1"
type = "pci6221"
)" + options +
         R"(
[[wire]]
from = "Dev1.ao0"
to = "plant.u"
[[wire]]
from = "plant.y"
to = ")" +
         y_to + "\"\n" + faults;
}

/// The integrator with y on Dev1's ai0; `faults` on plant.u or plant.y.
std::string integrator(const std::string& faults) { return integrator_rig("Dev1.ai0", "", faults); }

/// x(t) at each ms over 0.5 s with ao0 stepped to 1 V at 0.1 s.
std::vector<double> step_response(const std::string& faults) {
  World w(parse_scenario(integrator(faults), "lin.toml"));
  std::vector<double> x;
  for (int ms = 0; ms <= 500; ++ms) {
    w.advance_to(milliseconds(ms));
    if (ms == 100) w.daq_board("Dev1")->write_ao_code(0, Pci6221::ao_code_for(1.0));
    x.push_back(w.plant_state()[0]);
  }
  return x;
}

TEST(SignalFaultTest, ATransportDelayOnThePlantInputShiftsTheResponseByExactlyD) {
  const auto plain = step_response("");
  const auto late = step_response(R"(
[[fault]]
name = "actuator-lag"
target = "plant.u"
kind = "delay"
delay_ms = 20
)");
  ASSERT_GT(plain[300], 0.19);  // it moved
  for (std::size_t ms = 0; ms + 20 < plain.size(); ++ms)
    ASSERT_NEAR(late[ms + 20], plain[ms], 1e-12) << "at " << ms << " ms";
}

TEST(SignalFaultTest, ADelayBetweenStepsInterpolatesTheDelayLine) {
  const auto plain = step_response("");
  const auto late = step_response(R"(
[[fault]]
name = "half-step"
target = "plant.u"
kind = "delay"
delay_ms = 10.5
)");
  // The input ramps from 0 to 1 over the half step it is late: x lags by 10.5 ms of a unit ramp.
  EXPECT_NEAR(late[300], plain[300] - 0.0105, 1e-4);
}

TEST(SignalFaultTest, OffsetScaleAndStuckActInTheirWindowOnly) {
  const auto offset = step_response(R"(
[[fault]]
name = "bias"
target = "plant.u"
kind = "offset"
offset = 0.5
from_s = 0.2
for_s = 0.1
)");
  const auto plain = step_response("");
  // 0.5 more for 0.1 s: 0.05 more from 0.3 s on.
  EXPECT_NEAR(offset[150], plain[150], 1e-12);
  EXPECT_NEAR(offset[400], plain[400] + 0.05, 1e-9);
  const auto stuck = step_response(R"(
[[fault]]
name = "frozen"
target = "plant.u"
kind = "stuck"
from_s = 0.05
)");
  EXPECT_NEAR(stuck[500], 0.0, 1e-12);  // stuck at its value when it began: 0 V
  const auto scaled = step_response(R"(
[[fault]]
name = "weak"
target = "plant.u"
kind = "scale"
scale = 0.5
)");
  EXPECT_NEAR(scaled[500], plain[500] * 0.5, 1e-6);
}

TEST(SignalFaultTest, NoiseDrawsOncePerStepAndIsRecorded) {
  World w(parse_scenario(integrator(R"(
[[fault]]
name = "hiss"
target = "plant.y"
kind = "noise"
stddev = 0.01
for_s = 0.1
)"),
                         "lin.toml"));
  std::vector<double> draws;
  w.faults()->on_record([&](const FaultRecord& r) { draws.push_back(r.value.value_or(NAN)); });
  w.advance_to(milliseconds(300));
  ASSERT_EQ(draws.size(), 100u);  // steps at 0..99 ms (the window [0, 0.1) s)
  double sq = 0;
  for (double d : draws) sq += d * d;
  EXPECT_NEAR(std::sqrt(sq / 100.0), 0.01, 0.004);
}

// --- delay distributions ---------------------------------------------------------------------

DelayDistribution shape(DelayDistribution::Shape sh, double ms, double jitter) {
  DelayDistribution d;
  d.shape = sh;
  d.ms = ms;
  d.jitter_ms = jitter;
  return d;
}

TEST(DelayDistributionTest, EachShapesQuantileIsItsDefinition) {
  using Shape = DelayDistribution::Shape;
  // Uniform on [ms - j, ms + j].
  EXPECT_DOUBLE_EQ(delay_quantile(shape(Shape::kUniform, 2, 1), 0.25, 0.5), 1.5);
  // Normal truncated at ±3σ: the median, the truncation's ends, and Φ(1) = 0.841345 inside it.
  const auto n = shape(Shape::kNormal, 5, 1);
  EXPECT_NEAR(delay_quantile(n, 0.5, 0.5), 5.0, 1e-12);
  EXPECT_NEAR(delay_quantile(n, 0.0, 0.5), 2.0, 1e-9);
  EXPECT_NEAR(delay_quantile(n, 1.0, 0.5), 8.0, 1e-9);
  const double pa = normal_cdf(-3), pb = normal_cdf(3);
  EXPECT_NEAR(delay_quantile(n, (normal_cdf(1) - pa) / (pb - pa), 0.5), 6.0, 1e-9);
  // Normal near 0: truncated at 0, never negative.
  EXPECT_GE(delay_quantile(shape(Shape::kNormal, 1, 1), 1e-9, 0.5), 0.0);
  // Pareto of mean 1 and sd 0.5: α = 1 + √5, minimum (α - 1)/α, median minimum × 2^(1/α).
  const double alpha = 1.0 + std::sqrt(5.0), xm = (alpha - 1.0) / alpha;
  const auto p = shape(Shape::kPareto, 1, 0.5);
  EXPECT_NEAR(delay_quantile(p, 0.0, 0.5), xm, 1e-12);
  EXPECT_NEAR(delay_quantile(p, 0.5, 0.5), xm * std::pow(2.0, 1.0 / alpha), 1e-12);
  EXPECT_NEAR(delay_quantile(p, 0.999, 0.5), xm * std::pow(1000.0, 1.0 / alpha), 1e-9);
  // Pareto-normal: ms + j (3 P + N)/√10 with P standardised (shape 3: mean 3/2, sd √3/2).
  const auto pn = shape(Shape::kParetoNormal, 3, 1);
  const double p_half = (std::pow(2.0, 1.0 / 3.0) - 1.5) / (std::sqrt(3.0) / 2.0);
  EXPECT_NEAR(delay_quantile(pn, 0.5, 0.5), 3.0 + 3.0 * p_half / std::sqrt(10.0), 1e-12);
  EXPECT_NEAR(delay_quantile(pn, 0.5, normal_cdf(1.0)),
              3.0 + (3.0 * p_half + 1.0) / std::sqrt(10.0), 1e-9);
  EXPECT_EQ(delay_quantile(shape(Shape::kParetoNormal, 0.1, 1), 0.0, 1e-6), 0.0);  // not negative
  // Empirical: the sorted samples at u = k/(n - 1), linear between them.
  DelayDistribution e;
  e.shape = Shape::kEmpirical;
  e.samples_ms = {0.2, 0.3, 0.5, 1.5};
  EXPECT_DOUBLE_EQ(delay_quantile(e, 0.0, 0.5), 0.2);
  EXPECT_DOUBLE_EQ(delay_quantile(e, 1.0 / 3.0, 0.5), 0.3);
  EXPECT_DOUBLE_EQ(delay_quantile(e, 5.0 / 6.0, 0.5), 1.0);
  EXPECT_DOUBLE_EQ(delay_quantile(e, 1.0, 0.5), 1.5);
}

/// n delays drawn by a bus delay fault with these keys, through the World.
std::vector<double> delays(const std::string& keys, int n) {
  World w(parse_scenario(rig("[[fault]]\nname = \"late\"\ntarget = \"i2c-1/0x58\"\nkind = "
                             "\"delay\"\n" +
                             keys),
                         "f.toml"));
  std::vector<double> out;
  w.faults()->on_record([&](const FaultRecord& r) { out.push_back(r.value.value_or(NAN)); });
  for (int i = 0; i < n; ++i) {
    const auto r = read(w, 0x58, 13);
    EXPECT_NEAR(static_cast<double>(r.result.delay_ns) * 1e-6, out.back(), 1e-6);  // as drawn
  }
  return out;
}
std::pair<double, double> mean_sd(const std::vector<double>& v) {
  double m = 0, q = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) q += (x - m) * (x - m);
  return {m, std::sqrt(q / static_cast<double>(v.size() - 1))};
}
double lag1(const std::vector<double>& v) {
  const auto [m, sd] = mean_sd(v);
  double c = 0;
  for (std::size_t i = 1; i < v.size(); ++i) c += (v[i] - m) * (v[i - 1] - m);
  return c / static_cast<double>(v.size() - 1) / (sd * sd);
}

TEST(DelayDistributionTest, DrawsHaveTheDeclaredMeanAndSpreadAndCorrelation) {
  constexpr int kN = 20'000;
  // Pareto: mean 1 ms, sd 0.5 ms; a tail a normal law of that spread never has.
  const auto p = delays("distribution = \"pareto\"\ndelay_ms = 1\njitter_ms = 0.5\n", kN);
  const auto [pm, psd] = mean_sd(p);
  EXPECT_NEAR(pm, 1.0, 0.02);
  EXPECT_NEAR(psd, 0.5, 0.1);  // (a heavy tail: its sample sd converges slowly)
  const auto beyond = std::count_if(p.begin(), p.end(), [](double x) { return x > 3.5; });
  EXPECT_GT(beyond, 40);  // P(X > mean + 5 sd) = 0.0052 for this α: ~104 of 20 000
  EXPECT_GE(*std::min_element(p.begin(), p.end()), (std::sqrt(5.0)) / (1.0 + std::sqrt(5.0)));
  // Pareto-normal: mean 3, sd 1 (nothing clamped at 0 that far from it).
  const auto pn = delays("distribution = \"paretonormal\"\ndelay_ms = 3\njitter_ms = 1\n", kN);
  const auto [nm, nsd] = mean_sd(pn);
  EXPECT_NEAR(nm, 3.0, 0.04);
  EXPECT_NEAR(nsd, 1.0, 0.1);
  // Independent draws, and AR(1)-correlated ones with the same distribution.
  EXPECT_NEAR(lag1(delays("distribution = \"normal\"\ndelay_ms = 5\njitter_ms = 1\n", kN)), 0.0,
              0.03);
  const auto c =
      delays("distribution = \"normal\"\ndelay_ms = 5\njitter_ms = 1\ncorrelation = 0.8\n", kN);
  EXPECT_NEAR(lag1(c), 0.8, 0.03);
  const auto [cm, csd] = mean_sd(c);
  EXPECT_NEAR(cm, 5.0, 0.08);
  EXPECT_NEAR(csd, 0.9866, 0.05);  // the sd of a normal truncated at ±3σ
  // Empirical: only the table's range, its median in the middle.
  auto e = delays("distribution = \"empirical\"\nsamples_ms = [0.9, 0.2, 0.4, 0.3, 2.0]\n", kN);
  EXPECT_GE(*std::min_element(e.begin(), e.end()), 0.2);
  EXPECT_LE(*std::max_element(e.begin(), e.end()), 2.0);
  std::nth_element(e.begin(), e.begin() + kN / 2, e.end());
  EXPECT_NEAR(e[kN / 2], 0.4, 0.02);
}

// --- triggers: bursts and events --------------------------------------------------------------

TEST(FaultTriggerTest, AGilbertElliottBurstFailsInRunsOfTheDeclaredMeanLength) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "bursty"
target = "i2c-1/0x58"
kind = "nack_address"
burst = { enter = 0.05, leave = 0.25 }
)"),
                         "f.toml"));
  std::vector<bool> failed;
  for (int i = 0; i < 40'000; ++i)
    failed.push_back(read(w, 0x58, 13).result.status == I2cStatus::kAddressNack);
  const auto n = static_cast<double>(std::count(failed.begin(), failed.end(), true));
  EXPECT_NEAR(n / 40'000.0, 0.05 / 0.3, 0.015);  // the share of matches inside bursts
  int runs = 0;
  for (std::size_t i = 0; i < failed.size(); ++i) runs += failed[i] && (i == 0 || !failed[i - 1]);
  EXPECT_NEAR(n / runs, 1.0 / 0.25, 0.3);  // mean burst length: 1/leave
  EXPECT_EQ(w.faults()->count(0).applied, static_cast<std::uint64_t>(n));
}

TEST(FaultTriggerTest, AWindowAfterAnEventOpensAtTheFirstOneAndNotBefore) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "after-wake"
target = "i2c-1/0x58"
kind = "nack_address"
after_event = "wake"
from_s = 0.01
for_s = 0.02
)"),
                         "f.toml"));
  std::vector<FaultRecord> records;
  w.faults()->on_record([&](const FaultRecord& r) { records.push_back(r); });
  auto status_at = [&](int ms) {
    w.advance_to(milliseconds(ms));
    return read(w, 0x58, 13).result.status;
  };
  EXPECT_EQ(status_at(5), I2cStatus::kOk);
  EXPECT_EQ(status_at(15), I2cStatus::kOk);  // [0.01, 0.03) s of engine time: not yet
  w.advance_to(milliseconds(50));
  ASSERT_EQ(write(w, 0x68, {0x6B, 0x00}).status, I2cStatus::kOk);  // the IMU wakes: "wake"
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0].effect, "window opens after \"wake\"");
  EXPECT_DOUBLE_EQ(*records[0].value, 0.06);
  EXPECT_EQ(status_at(55), I2cStatus::kOk);
  EXPECT_EQ(status_at(60), I2cStatus::kAddressNack);
  EXPECT_EQ(status_at(79), I2cStatus::kAddressNack);
  EXPECT_EQ(status_at(80), I2cStatus::kOk);
  // A second wake does not reopen it.
  ASSERT_EQ(write(w, 0x68, {0x6B, 0x40}).status, I2cStatus::kOk);  // sleep
  ASSERT_EQ(write(w, 0x68, {0x6B, 0x00}).status, I2cStatus::kOk);  // wake again
  EXPECT_EQ(status_at(95), I2cStatus::kOk);
  EXPECT_EQ(w.faults()->count(0).applied, 2u);
  EXPECT_EQ(w.faults()->count(0).opened, milliseconds(50));
}

TEST(SignalFaultTest, NoiseInBurstsDrawsOnlyInsideThem) {
  World w(parse_scenario(integrator(R"(
[[fault]]
name = "crackle"
target = "plant.y"
kind = "noise"
stddev = 0.01
burst = { enter = 0.01, leave = 0.1 }
)"),
                         "lin.toml"));
  std::uint64_t draws = 0;
  w.faults()->on_record([&](const FaultRecord&) { ++draws; });
  w.advance_to(milliseconds(10'000));  // the default 10 s run: 10 000 steps of 1 ms
  EXPECT_NEAR(static_cast<double>(draws) / 10'000.0, 0.01 / 0.11, 0.03);
}

// --- DAQ-channel faults -----------------------------------------------------------------------

/// The integrator rig from x = `x0`.
std::string encoder_free_integrator_from(double x0, const std::string& faults) {
  std::string s = integrator(faults);
  const std::string at = "D = [[0]]\n";
  s.insert(s.find(at) + at.size(), "initial_state = [" + std::to_string(x0) + "]\n");
  return s;
}

/// The volts the board's ADC reads on AI `pin` (±10 V range, RSE), to its resolution.
double ai_volts(World& w, std::uint8_t pin) {
  DaqChannel ch;
  ch.index = pin;
  return w.daq_board("Dev1")->ai_code(ch) * Pci6221::ai_lsb(0);
}

TEST(DaqFaultTest, AnAiOffsetActsAtTheAdcAndNotOnThePlant) {
  World w(parse_scenario(encoder_free_integrator_from(1.0, R"(
[[fault]]
name = "ai-bias"
target = "Dev1/ai0"
kind = "offset"
offset = 0.5
from_s = 0.1
for_s = 0.1
)"),
                         "lin.toml"));
  w.advance_to(milliseconds(50));
  EXPECT_NEAR(ai_volts(w, 0), 1.0, 1e-3);
  w.advance_to(milliseconds(150));
  EXPECT_NEAR(ai_volts(w, 0), 1.5, 1e-3);        // the conversion is biased
  EXPECT_NEAR(w.signal("plant.y"), 1.0, 1e-12);  // the plant is not
  EXPECT_NEAR(ai_volts(w, 1), 0.0, 1e-3);        // nor another pin
  w.advance_to(milliseconds(250));
  EXPECT_NEAR(ai_volts(w, 0), 1.0, 1e-3);
  EXPECT_GT(w.faults()->count(0).applied, 0u);
}

TEST(DaqFaultTest, AClippedAoHoldsTheOutputWithinItsLimitsAndThePlantSeesIt) {
  World w(parse_scenario(integrator(R"(
[[fault]]
name = "ao-clip"
target = "Dev1/ao0"
kind = "clipped"
max_v = 2.0
from_s = 0.1
for_s = 0.1
)"),
                         "lin.toml"));
  Pci6221& b = *w.daq_board("Dev1");
  b.write_ao_code(0, Pci6221::ao_code_for(5.0));
  w.advance_to(milliseconds(99));
  EXPECT_NEAR(b.ao_output(0), 5.0, 1e-3);
  w.advance_to(milliseconds(100));
  const double x0 = w.signal("plant.x");
  w.advance_to(milliseconds(150));
  EXPECT_NEAR(b.ao_output(0), 2.0, 1e-12);
  EXPECT_EQ(b.sample(DaqChannel{DaqChannel::Kind::kAo, 0, AiTerminal::kRse, 0}),
            static_cast<std::uint32_t>(Pci6221::ao_code_for(5.0)));  // the DAC's code is not
  w.advance_to(milliseconds(200));
  EXPECT_NEAR(w.signal("plant.x") - x0, 2.0 * 0.1, 2.0 * 0.002);  // x' = u, u clipped to 2 V
  EXPECT_NEAR(b.ao_output(0), 5.0, 1e-3);
}

TEST(DaqFaultTest, AnEffectALaterFaultOnTheChannelDiscardsIsNotApplied) {
  World w(parse_scenario(integrator(R"(
[[fault]]
name = "bias"
target = "Dev1/ao0"
kind = "offset"
offset = 0.5
[[fault]]
name = "held"
target = "Dev1/ao0"
kind = "stuck"
value = 3.0
from_s = 0.1
for_s = 0.1
)"),
                         "lin.toml"));
  w.daq_board("Dev1")->write_ao_code(0, Pci6221::ao_code_for(1.0));
  w.advance_to(milliseconds(300));
  EXPECT_NEAR(w.daq_board("Dev1")->ao_output(0), 1.5, 1e-3);
  // The offset acted at t = 0 and the steps at 1..99 and 200..300 ms: inside [0.1, 0.2) s the
  // stuck value replaced it.
  EXPECT_EQ(w.faults()->count(0).applied, 1u + 99u + 101u);
  EXPECT_EQ(w.faults()->count(1).applied, 100u);
}

TEST(DaqFaultTest, AiNoiseDrawsAtEveryConversionOfABufferedScan) {
  World w(parse_scenario(integrator(R"(
[time]
step_ms = 1.0
[[fault]]
name = "hiss"
target = "Dev1/ai0"
kind = "noise"
stddev = 0.1
)"),
                         "lin.toml"));
  std::vector<FaultRecord> records;
  w.faults()->on_record([&](const FaultRecord& r) { records.push_back(r); });
  Pci6221& b = *w.daq_board("Dev1");
  DaqChannel ch;
  const auto id = b.start_acquisition({ch}, SimTime{0}, microseconds(200), 50, 100, 1000);
  w.advance_to(milliseconds(11));  // 50 scans at 5 kHz within 11 plant steps of 1 ms
  const auto fetched = b.fetch(id, 100);
  ASSERT_EQ(records.size(), 50u);  // one draw per conversion, not one per plant step
  EXPECT_LE(records[0].time, microseconds(200));
  for (std::size_t i = 0; i < records.size(); ++i)  // at its instant on the sample clock
    EXPECT_EQ(records[i].time - records[0].time, microseconds(200) * static_cast<int>(i)) << i;
  ASSERT_EQ(fetched.values.size(), 50u);
  std::set<std::uint32_t> distinct(fetched.values.begin(), fetched.values.end());
  EXPECT_GT(distinct.size(), 30u);  // 0.1 V of noise is ~330 LSB: nearly every scan differs
}

TEST(DaqFaultTest, AClipNeverReachedOrADelayOnAConstantChangesNothingAndIsNotApplied) {
  World w(parse_scenario(integrator(R"(
[[fault]]
name = "ao-clip"
target = "Dev1/ao0"
kind = "clipped"
min_v = -5.0
max_v = 5.0
[[fault]]
name = "lag"
target = "plant.u"
kind = "delay"
delay_ms = 3
)"),
                         "lin.toml"));
  Pci6221& b = *w.daq_board("Dev1");
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));  // within the clip, and constant from t = 0
  w.advance_to(milliseconds(300));
  EXPECT_EQ(w.faults()->count(0).applied, 0u);
  EXPECT_EQ(w.faults()->count(1).applied, 0u);
  b.write_ao_code(0, Pci6221::ao_code_for(6.0));  // beyond it: clipped; and a step to delay
  w.advance_to(milliseconds(400));
  EXPECT_GT(w.faults()->count(0).applied, 50u);
  EXPECT_EQ(w.faults()->count(1).applied, 3u);  // the 3 steps the delay line still held 1 V
}

/// The integrator with an encoder (500 pulses/rev) on Dev1 ctr0 following x in rad.
std::string encoder_rig(const std::string& faults) {
  return integrator_rig("Dev1.ctr0_encoder", "[device.options]\nctr0_pulses_per_rev = 500", faults);
}

TEST(DaqFaultTest, MissedCountsLoseEdgesForGoodAndOnlyOnThatCounter) {
  World w(parse_scenario(encoder_rig(R"(
[[fault]]
name = "skips"
target = "Dev1/ctr0"
kind = "missed_counts"
every_n = 10
from_s = 0.1
for_s = 0.1
)"),
                         "enc.toml"));
  Pci6221& b = *w.daq_board("Dev1");
  b.arm_counter(0, CounterConfig{});  // X4 on the ctr0 default terminals
  // 1 rad/s: 2000 X4 edges per turn, 318.3 edges per 0.1 s.
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));
  const double u = b.ao_output(0);
  w.advance_to(milliseconds(300));
  const double edges = std::floor(w.signal("plant.x") * 2000.0 / (2.0 * M_PI));
  const auto missed = static_cast<double>(w.faults()->count(0).applied);
  EXPECT_NEAR(missed, std::floor(0.1 * u * 2000.0 / (2.0 * M_PI) / 10.0), 1.0);  // every 10th
  EXPECT_EQ(static_cast<double>(static_cast<std::int32_t>(b.counter_value(0))), edges - missed);
}

TEST(DaqFaultTest, SpuriousCountsAddEdgesAndTheFirstFaultOnAnEdgeDecides) {
  World w(parse_scenario(encoder_rig(R"(
[[fault]]
name = "bounce"
target = "Dev1/ctr0"
kind = "spurious_counts"
every_n = 4
from_s = 0.1
for_s = 0.1
[[fault]]
name = "skips"
target = "Dev1/ctr0"
kind = "missed_counts"
every_n = 2
from_s = 0.1
for_s = 0.1
)"),
                         "enc.toml"));
  Pci6221& b = *w.daq_board("Dev1");
  b.arm_counter(0, CounterConfig{});
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));
  w.advance_to(milliseconds(300));
  const double edges = std::floor(w.signal("plant.x") * 2000.0 / (2.0 * M_PI));
  const auto doubled = static_cast<double>(w.faults()->count(0).applied);
  const auto missed = static_cast<double>(w.faults()->count(1).applied);
  // Of the window's edges every 4th is doubled; of the others, every 2nd of its own count is
  // missed (an edge the first fault took is not the second's).
  EXPECT_GT(doubled, 0);
  EXPECT_GT(missed, 0);
  EXPECT_EQ(static_cast<double>(static_cast<std::int32_t>(b.counter_value(0))),
            edges + doubled - missed);
}

// --- device faults: dropout --------------------------------------------------------------------

/// The MPU-9150 awake at 100 Hz (DLPF_CFG 1: 1 kHz, SMPLRT_DIV 9; PS-MPU-9150A §4.2, RM-MPU-9150A
/// §4.2), its accelerometer into the FIFO (6 bytes a sample).
void start_imu_at_100_hz(World& w) {
  ASSERT_EQ(write(w, 0x68, {0x6B, 0x01}).status, I2cStatus::kOk);  // PWR_MGMT_1: awake, PLL X
  ASSERT_EQ(write(w, 0x68, {0x19, 9}).status, I2cStatus::kOk);     // SMPLRT_DIV
  ASSERT_EQ(write(w, 0x68, {0x1A, 1}).status, I2cStatus::kOk);     // CONFIG: DLPF_CFG 1
  ASSERT_EQ(write(w, 0x68, {0x23, 0x08}).status, I2cStatus::kOk);  // FIFO_EN: ACCEL
  ASSERT_EQ(write(w, 0x68, {0x6A, 0x40}).status, I2cStatus::kOk);  // USER_CTRL: FIFO_EN
}
unsigned fifo_count(World& w) {
  const auto r = read(w, 0x68, 0x72, 2);  // FIFO_COUNTH, FIFO_COUNTL
  return r.data.size() == 2 ? (r.data[0] << 8u) | r.data[1] : 0xFFFFu;
}
bool data_ready(World& w) { return (read(w, 0x68, 0x3A).data.at(0) & 1u) != 0; }  // INT_STATUS

TEST(DeviceFaultTest, ADropoutStopsDataReadyAndTheFifoAndTheRegistersHoldTheirLastSample) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "imu-out"
target = "imu"
kind = "dropout"
from_s = 0.1
for_s = 0.1
)"),
                         "f.toml"));
  std::vector<FaultRecord> records;
  w.faults()->on_record([&](const FaultRecord& r) { records.push_back(r); });
  start_imu_at_100_hz(w);
  w.advance_to(milliseconds(95));
  EXPECT_TRUE(data_ready(w));  // (and reading INT_STATUS clears it)
  const unsigned before = fifo_count(w);
  EXPECT_GE(before, 6u * 9);  // 9 or 10 samples in 95 ms
  w.advance_to(milliseconds(99));
  const auto last = read(w, 0x68, 0x3B, 6).data;  // ACCEL_XOUT_H..ACCEL_ZOUT_L
  const unsigned at_start = fifo_count(w);
  EXPECT_TRUE(data_ready(w) || at_start == before);
  // Inside the window: no sample arrives.
  for (int ms = 105; ms < 200; ms += 10) {
    w.advance_to(milliseconds(ms));
    EXPECT_FALSE(data_ready(w)) << ms << " ms";
    EXPECT_EQ(fifo_count(w), at_start) << ms << " ms";
    EXPECT_EQ(read(w, 0x68, 0x3B, 6).data, last) << ms << " ms";
  }
  // After it: samples again.
  w.advance_to(milliseconds(215));
  EXPECT_TRUE(data_ready(w));
  EXPECT_GE(fifo_count(w), at_start + 6u);
  EXPECT_EQ(w.faults()->count(0).applied, 10u);  // the samples at 100, 110, ..., 190 ms
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].effect, "samples stop");
  EXPECT_EQ(records[0].time, milliseconds(100));
  EXPECT_EQ(records[1].effect, "samples resume");
  EXPECT_EQ(records[1].time, milliseconds(200));
  EXPECT_EQ(records[1].seq, records[0].seq + 10);  // the sample clock kept counting
}

TEST(DeviceFaultTest, ADropoutInsideAnotherChangesNothingAndIsNotApplied) {
  World w(parse_scenario(rig(R"(
[[fault]]
name = "outer"
target = "imu"
kind = "dropout"
from_s = 0.1
for_s = 0.3
[[fault]]
name = "inner"
target = "imu"
kind = "dropout"
from_s = 0.2
for_s = 0.1
)"),
                         "f.toml"));
  start_imu_at_100_hz(w);
  w.advance_to(milliseconds(500));
  EXPECT_EQ(w.faults()->count(0).applied, 30u);
  EXPECT_EQ(w.faults()->count(1).applied, 0u);  // every sample it would drop was already lost
}

TEST(DeviceFaultTest, ADropoutOfASleepingImuChangesNothingAndIsNotApplied) {
  World w(parse_scenario(rig("[[fault]]\nname = \"out\"\ntarget = \"imu\"\nkind = "
                             "\"dropout\"\n"),
                         "f.toml"));
  w.advance_to(milliseconds(300));  // never woken: the part takes no samples to drop
  EXPECT_EQ(w.faults()->count(0).applied, 0u);
}

TEST(DeviceFaultTest, ADropoutWithAProbabilityLosesSamplesOneByOne) {
  World w(parse_scenario(rig("[[fault]]\nname = \"lossy\"\ntarget = \"imu\"\nkind = "
                             "\"dropout\"\nprobability = 0.25\n"),
                         "f.toml"));
  std::vector<FaultRecord> records;
  w.faults()->on_record([&](const FaultRecord& r) { records.push_back(r); });
  start_imu_at_100_hz(w);
  w.advance_to(milliseconds(1'005));  // 100 samples: the FIFO holds those that came
  EXPECT_EQ(fifo_count(w), 6u * (100u - static_cast<unsigned>(records.size())));
  w.advance_to(milliseconds(10'005));  // 1000 samples
  const auto lost = static_cast<double>(records.size());
  EXPECT_NEAR(lost, 250.0, 55.0);  // binomial(1000, 0.25): sd 13.7
  EXPECT_EQ(w.faults()->count(0).applied, records.size());
  for (const FaultRecord& r : records) EXPECT_EQ(r.effect, "sample dropped");
}

// --- replay ----------------------------------------------------------------------------------

/// Every effect the World applies until `until`, as the engine writes it into faults.jsonl;
/// `replay`: the log to replay.
std::vector<nlohmann::json> effects(const std::string& text, SimTime until,
                                    std::optional<FaultReplay> replay = {}) {
  World w(parse_scenario(text, "f.toml"), std::move(replay));
  std::vector<nlohmann::json> out;
  w.faults()->on_record([&](const FaultRecord& r) {
    out.push_back(nlohmann::json::parse(fault_record_line(r)));  // the line the engine writes
  });
  start_imu_at_100_hz(w);
  for (SimTime t = milliseconds(2); t < until; t += milliseconds(2)) {
    w.advance_to(t);
    (void)read(w, 0x68, 0x3B, 6);
  }
  if (const auto st = w.faults()->replay_status()) {
    EXPECT_EQ(st->diverged, "");
    EXPECT_EQ(st->matched, st->lines);
  }
  return out;
}

TEST(FaultReplayTest, AReplayedLogGivesTheSameEffectsUnderAnotherSeed) {
  const std::string faults = R"(
[[fault]]
name = "flaky"
target = "i2c-1/0x68"
from_s = 0.01
kind = "nack_address"
probability = 0.2
[[fault]]
name = "late"
target = "i2c-1"
from_s = 0.01
kind = "delay"
distribution = "paretonormal"
delay_ms = 1
jitter_ms = 0.5
correlation = 0.5
probability = 0.5
[[fault]]
name = "bursty"
target = "i2c-1/0x68"
kind = "timeout"
from_s = 0.01
burst = { enter = 0.05, leave = 0.3 }
[[fault]]
name = "flips"
target = "i2c-1/0x68/0x3b"
from_s = 0.01
kind = "bitflip"
bit_rate = 0.1
[[fault]]
name = "lossy"
target = "imu"
from_s = 0.01
kind = "dropout"
probability = 0.3
)";
  const auto original = effects(rig(faults, "7"), milliseconds(400));
  ASSERT_GT(original.size(), 100u);
  std::set<std::string> kinds;
  for (const auto& j : original) kinds.insert(j["fault"].get<std::string>());
  EXPECT_EQ(kinds.size(), 5u);  // every fault drew
  const auto path = std::filesystem::temp_directory_path() /
                    ("hil-faults-replay-test-" + std::to_string(::getpid()) + ".jsonl");
  {
    std::ofstream f(path);
    for (const auto& j : original) f << j.dump() << "\n";
  }
  const Scenario other = parse_scenario(rig(faults, "8"), "f.toml");
  EXPECT_NE(effects(rig(faults, "8"), milliseconds(400)), original);  // seed 8 draws otherwise
  EXPECT_EQ(effects(rig(faults, "8"), milliseconds(400), read_fault_replay(path, other)), original);
  std::filesystem::remove(path);
}

// --- what cannot be applied is refused at load -------------------------------------------------

TEST(FaultLoadTest, WhatCannotBeAppliedIsRefusedNamingTheKey) {
  auto fault = [](const std::string& body) { return rig("[[fault]]\nname = \"f\"\n" + body); };
  EXPECT_NE(error_of(fault("target = \"i2c-1/0x68\"\nkind = \"stuck\"\n"))
                .find("fault[0].kind': \"stuck\" acts on a signal, not on \"i2c-1/0x68\""),
            std::string::npos)
      << error_of(fault("target = \"i2c-1/0x68\"\nkind = \"stuck\"\n"));
  EXPECT_NE(error_of(fault("target = \"loop\"\nkind = \"offset\"\noffset = 1\n"))
                .find("\"offset\" acts on a signal, not on \"loop\"; kinds on the controller "
                      "loop: call_cpu, loop_cpu, wake_latency"),
            std::string::npos)
      << error_of(fault("target = \"loop\"\nkind = \"offset\"\noffset = 1\n"));
  // The bench rig has no DAQ board.
  EXPECT_NE(error_of(fault("target = \"Dev1/ai0\"\nkind = \"offset\"\noffset = 1\n"))
                .find("no DAQ board is named \"Dev1\"; boards: none"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-2/0x68\"\nkind = \"timeout\"\n"))
                .find("bus 2 is not declared"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1/0x50\"\nkind = \"timeout\"\n"))
                .find("no device answers at 0x50 on bus 1"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1/0x68\"\nkind = \"delay\"\ndelay_ms = 1\n"
                           "jitter_ms = 1\n"))
                .find("'fault[0].jitter_ms': unknown key (keys of a delay fault on an I2C "
                      "target:"),
            std::string::npos)
      << error_of(
             fault("target = \"i2c-1/0x68\"\nkind = \"delay\"\ndelay_ms = 1\njitter_ms = 1\n"));
  EXPECT_NE(error_of(fault("target = \"i2c-1/0x68\"\nkind = \"timeout\"\nevery_n = 2\n"
                           "probability = 0.5\n"))
                .find("at most one of at_transfer, every_n, probability and burst"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1/0x68\"\nkind = \"nack\"\n")).find("not a fault kind"),
            std::string::npos);
  // Addresses and registers in hex only (104 would silently be 0x68); no effect is no fault.
  EXPECT_NE(
      error_of(fault("target = \"i2c-1/104\"\nkind = \"timeout\"\n")).find("expected \"i2c-N\""),
      std::string::npos);
  EXPECT_NE(
      error_of(fault("target = \"i2c-01/0x68\"\nkind = \"timeout\"\n")).find("expected \"i2c-N\""),
      std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1/0x68\"\nkind = \"delay\"\ndelay_ms = 0\n"))
                .find("delay_ms = 0 does nothing"),
            std::string::npos);
  EXPECT_NE(error_of(rig("[[fault]]\nname = \"a\"\ntarget = \"i2c-1\"\nkind = \"timeout\"\n"
                         "[[fault]]\nname = \"a\"\ntarget = \"i2c-1\"\nkind = \"timeout\"\n"))
                .find("used twice"),
            std::string::npos);
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"plant.x\"\nkind = "
                                "\"offset\"\noffset = 1\n"))
                .find("\"plant.x\" is on no wire"),
            std::string::npos)
      << error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"plant.x\"\nkind = "
                             "\"offset\"\noffset = 1\n"));
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"plant.u\"\nkind = "
                                "\"offset\"\noffset = 1\nprobability = 0.5\n"))
                .find("acts at every plant step of its window"),
            std::string::npos);  // Device faults: on a device with a sample clock, by its name.
  EXPECT_NE(error_of(fault("target = \"md25\"\nkind = \"dropout\"\n"))
                .find("device \"md25\" (md25) has no dropout: dropout acts on a device with a "
                      "sample clock; here: imu"),
            std::string::npos)
      << error_of(fault("target = \"md25\"\nkind = \"dropout\"\n"));
  EXPECT_NE(error_of(fault("target = \"imux\"\nkind = \"dropout\"\n"))
                .find("no device is named \"imux\" (did you mean \"imu\"?)"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"timeout\"\nafter_event = \"wak\"\n"))
                .find("nothing in this scenario can emit a \"wak\" event (did you mean \"wake\"?)"),
            std::string::npos)
      << error_of(fault("target = \"i2c-1\"\nkind = \"timeout\"\nafter_event = \"wak\"\n"));
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"timeout\"\nburst = { enter = 0.1 }\n"))
                .find("a burst needs enter and leave"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"timeout\"\nburst = { enter = 0.1, "
                           "leave = 0.1, in_burst = 0.5, outside = 0.5 }\n"))
                .find("not a burst"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"timeout\"\nburst = { enter = 0.1, "
                           "leave = 0.1, lenght = 3 }\n"))
                .find("unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"delay\"\ndistribution = "
                           "\"empirical\"\ndelay_ms = 1\nsamples_ms = [1, 2]\n"))
                .find("an empirical delay takes samples_ms, not delay_ms or jitter_ms"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"delay\"\ndistribution = "
                           "\"empirical\"\nsamples_ms = [1]\n"))
                .find("at least 2 samples"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"delay\"\ndistribution = "
                           "\"pareto\"\ndelay_ms = 1\njitter_ms = 0\n"))
                .find("jitter_ms > 0"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"delay\"\ndelay_ms = 1\n"
                           "correlation = 0.5\n"))
                .find("nothing to correlate"),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"i2c-1\"\nkind = \"delay\"\ndistribution = \"parteo\"\n"
                           "delay_ms = 1\n"))
                .find("(did you mean \"pareto\"?)"),
            std::string::npos);
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"Dev1/ctr0\"\nkind = "
                                "\"offset\"\noffset = 1\n"))
                .find("\"offset\" does not act on a counter (\"Dev1/ctr0\"); kinds on one: "
                      "missed_counts, spurious_counts"),
            std::string::npos)
      << error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"Dev1/ctr0\"\nkind = "
                             "\"offset\"\noffset = 1\n"));
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"Dev1/ao1\"\nkind = "
                                "\"offset\"\noffset = 1\n"))
                .find("nothing is wired to Dev1.ao1, so a fault on it would act on nothing"),
            std::string::npos);
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"Dev1/ai16\"\nkind = "
                                "\"offset\"\noffset = 1\n"))
                .find("a PCI-6221 has 16 AI channels (0..15)"),
            std::string::npos);
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"Dev2/ai0\"\nkind = "
                                "\"offset\"\noffset = 1\n"))
                .find("no DAQ board is named \"Dev2\""),
            std::string::npos);
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"Dev1/ai0\"\nkind = "
                                "\"clipped\"\nmax_v = 1\n"))
                .find("\"clipped\" does not act on an AI channel"),
            std::string::npos);
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"Dev1/ao0\"\nkind = "
                                "\"clipped\"\nmin_v = 1\nmax_v = 1\n"))
                .find("max_v 1 is not above min_v 1"),
            std::string::npos);
  EXPECT_NE(error_of(integrator("[[fault]]\nname = \"f\"\ntarget = \"Dev1/dio0\"\nkind = "
                                "\"stuck\"\n"))
                .find("a DAQ channel is \"BOARD/aiN\""),
            std::string::npos);
  EXPECT_NE(error_of(fault("target = \"imu\"\nkind = \"stuck\"\n"))
                .find("\"stuck\" acts on a signal, not on \"imu\"; kinds on a device: dropout"),
            std::string::npos)
      << error_of(fault("target = \"imu\"\nkind = \"stuck\"\n"));
}

TEST(FaultLoadTest, TheFaultSeedDefaultsToTheRunSeedAndIsRecorded) {
  const Scenario s = parse_scenario(R"(
[plant]
type = "bench"
[[bus]]
number = 1
[[device]]
name = "imu"
type = "mpu9150"
[run]
seed = 42
[[fault]]
name = "f"
target = "i2c-1"
kind = "timeout"
)",
                                    "f.toml");
  EXPECT_EQ(s.fault_seed, 42u);
  EXPECT_NE(resolved_toml(s).find("[faults]\nseed = 42"), std::string::npos) << resolved_toml(s);
  // A scenario without faults records none (its resolved file is what it was before faults).
  EXPECT_EQ(resolved_toml(parse_scenario(rig("").substr(0, rig("").find("[faults]")), "n.toml"))
                .find("faults"),
            std::string::npos);
}

}  // namespace
}  // namespace hil::emulator
