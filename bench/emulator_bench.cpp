// SPDX-License-Identifier: MIT
// In-process costs (Google Benchmark). Compare each against the baseline in the same run:
// BM_IoctlDevNull is one real ioctl system call, the cheapest kernel path there is.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <linux/i2c-dev.h>

#include <boost/numeric/odeint.hpp>

#include "emulator/devices/mpu9150.hpp"
#include "emulator/scenario.hpp"
#include "emulator/world.hpp"
#include "plants/balance_robot.hpp"

namespace {

using namespace hil;

void BM_IoctlDevNull(benchmark::State& state) {
  const int fd = open("/dev/null", O_RDWR);
  unsigned long funcs = 0;
  for (auto _ : state) benchmark::DoNotOptimize(ioctl(fd, I2C_FUNCS, &funcs));
  close(fd);
}
BENCHMARK(BM_IoctlDevNull);

void BM_WorldRegisterRead(benchmark::State& state) {
  emulator::World world(emulator::load_scenario(HIL_SOURCE_DIR "/scenarios/md25_bench.toml"));
  std::vector<protocol::I2cMessage> t{{0x68, 0, {0x75}}, {0x68, protocol::msg_flags::kRead, {0}}};
  for (auto _ : state) {
    t[1].data.assign(1, 0);
    benchmark::DoNotOptimize(world.transfer(1, t));
  }
}
BENCHMARK(BM_WorldRegisterRead);

/// md25_bench with ten faults declared whose windows never open: five on the IMU's address (the
/// transfer BM_WorldRegisterRead makes) and five on wired signals. Compare with the runs without
/// (issue #14: a register read ≤ 1.1×, a second of the World ≤ 1.1×).
emulator::Scenario with_ten_idle_faults() {
  std::string text = "extends = \"" HIL_SOURCE_DIR "/scenarios/md25_bench.toml\"\n";
  // kind and its keys, for the IMU's address and for five wired signals
  const char* bus_kinds[] = {"nack_address\"", "timeout\"", "stale\"", "bitflip\"\nbit_rate = 0.1",
                             "delay\"\ndelay_ms = 1"};
  const char* signals[] = {"plant.left_voltage_v", "plant.right_voltage_v", "plant.left_angle_rad",
                           "plant.right_angle_rad", "plant.left_current_a"};
  for (int i = 0; i < 5; ++i)
    text += "[[fault]]\nname = \"bus" + std::to_string(i) +
            "\"\ntarget = \"i2c-1/0x68\"\nfrom_s = 1e6\nkind = \"" + bus_kinds[i] + "\n";
  for (int i = 0; i < 5; ++i)
    text += "[[fault]]\nname = \"signal" + std::to_string(i) + "\"\ntarget = \"" + signals[i] +
            "\"\nfrom_s = 1e6\nkind = \"" +
            (i % 2 != 0 ? "noise\"\nstddev = 0.1" : "offset\"\noffset = 1") + "\n";
  return emulator::parse_scenario(text, HIL_SOURCE_DIR "/scenarios/bench_idle_faults.toml");
}

void BM_WorldRegisterReadTenIdleFaults(benchmark::State& state) {
  emulator::World world(with_ten_idle_faults());
  std::vector<protocol::I2cMessage> t{{0x68, 0, {0x75}}, {0x68, protocol::msg_flags::kRead, {0}}};
  for (auto _ : state) {
    t[1].data.assign(1, 0);
    benchmark::DoNotOptimize(world.transfer(1, t));
  }
}
BENCHMARK(BM_WorldRegisterReadTenIdleFaults);

void BM_WorldAdvanceOneSecondTenIdleFaults(benchmark::State& state) {
  emulator::World world(with_ten_idle_faults());
  emulator::SimTime t{0};
  for (auto _ : state) {
    t += std::chrono::seconds(1);
    world.advance_to(t);
  }
}
BENCHMARK(BM_WorldAdvanceOneSecondTenIdleFaults)->Unit(benchmark::kMillisecond);

void BM_WorldAdvanceOneSecond(benchmark::State& state) {
  emulator::World world(emulator::load_scenario(HIL_SOURCE_DIR "/scenarios/md25_bench.toml"));
  emulator::SimTime t{0};
  for (auto _ : state) {
    t += std::chrono::seconds(1);
    world.advance_to(t);  // 1000 plant steps, MD25 ticks, MPU asleep
  }
}
BENCHMARK(BM_WorldAdvanceOneSecond)->Unit(benchmark::kMillisecond);

// One second of MPU-9150 device time at 1 kHz with FIFO (12-byte packets + 8 compass bytes) and
// the aux master reading the AK8975 every sample (target: <= 2 ms of CPU per simulated second).
void BM_Mpu9150OneSecondFifoAuxAt1kHz(benchmark::State& state) {
  emulator::I2cBus bus;
  emulator::Mpu9150 imu;
  imu.attach_to(bus);
  auto set = [&](std::uint8_t reg, std::uint8_t v) {
    std::vector<protocol::I2cMessage> t{{0x68, 0, {reg, v}}};
    bus.transfer(t);
  };
  for (auto [r, v] : std::initializer_list<std::pair<std::uint8_t, std::uint8_t>>{{0x6B, 0x01},
                                                                                  {0x1A, 0x01},
                                                                                  {0x19, 0x00},
                                                                                  {0x25, 0x8C},
                                                                                  {0x26, 0x02},
                                                                                  {0x27, 0x88},
                                                                                  {0x28, 0x0C},
                                                                                  {0x29, 0x0A},
                                                                                  {0x2A, 0x81},
                                                                                  {0x64, 0x01},
                                                                                  {0x23, 0x79},
                                                                                  {0x6A, 0x60}})
    set(r, v);
  emulator::SimTime t{0};
  for (auto _ : state) {
    t += std::chrono::seconds(1);
    imu.advance(t);  // 1000 samples; the FIFO overflows and keeps the newest 1024 bytes
  }
}
BENCHMARK(BM_Mpu9150OneSecondFifoAuxAt1kHz)->Unit(benchmark::kMillisecond);

// One fixed-step RK4 step of the balancing robot on fixed-size Eigen types (4 derivative calls).
void BM_BalanceRobotRk4Step(benchmark::State& state) {
  namespace odeint = boost::numeric::odeint;
  using S = plants::BalanceRobot::State<double>;
  const plants::BalanceRobot robot{plants::BalanceRobotParams{}};
  odeint::runge_kutta4<S, double, S, double, odeint::vector_space_algebra> rk4;
  S x = S::Zero();
  x(plants::BalanceRobot::kTilt) = 0.05;
  const plants::BalanceRobot::Input<double> u(1.0, 1.0);
  for (auto _ : state) {
    rk4.do_step([&](const S& s, S& d, double) { d = robot.derivative<double>(s, u); }, x, 0.0,
                1e-3);
    benchmark::DoNotOptimize(x);
    if (std::abs(x(plants::BalanceRobot::kTilt)) > 1.0) x.setZero();
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BalanceRobotRk4Step);

}  // namespace

BENCHMARK_MAIN();
