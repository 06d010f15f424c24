// SPDX-License-Identifier: MIT
// The C++ standard library's threads in virtual time: std::thread, std::mutex,
// std::condition_variable::wait_for (pthread_cond_clockwait on the steady clock),
// std::this_thread::sleep_until and sleep_for. A 10 ms I2C loop and a worker that waits for work
// with a 25 ms timeout; prints what it saw with the steady clock's time. Ends on SIGINT.
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <thread>

namespace {
std::atomic<bool> stop{false};
extern "C" void on_sigint(int) { stop = true; }
double seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

int main() {
  std::signal(SIGINT, on_sigint);
  const int fd = ::open("/dev/i2c-1", O_RDWR);
  if (fd < 0 || ::ioctl(fd, I2C_SLAVE, 0x58) != 0) {
    std::perror("threads_cpp_probe: /dev/i2c-1");
    return 2;
  }
  std::mutex m;
  std::condition_variable cv;
  long work = 0, done = 0;
  bool quit = false;
  std::thread worker([&] {
    std::unique_lock lock(m);
    while (!quit) {
      if (cv.wait_for(lock, std::chrono::milliseconds(25), [&] { return work > done || quit; })) {
        done = work;
        std::printf("worker t=%.6f took work %ld\n", seconds(), done);
      } else {
        std::printf("worker t=%.6f idle\n", seconds());
      }
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(7));
      lock.lock();
    }
  });
  auto next = std::chrono::steady_clock::now();
  for (long cycle = 0; !stop; ++cycle) {
    union i2c_smbus_data data;
    i2c_smbus_ioctl_data args{I2C_SMBUS_READ, 13, I2C_SMBUS_BYTE_DATA, &data};
    if (::ioctl(fd, I2C_SMBUS, &args) != 0) return 4;
    if (cycle % 3 == 0) {
      std::lock_guard lock(m);
      ++work;
      cv.notify_one();
    }
    next += std::chrono::milliseconds(10);
    std::this_thread::sleep_until(next);
  }
  {
    std::lock_guard lock(m);
    quit = true;
  }
  cv.notify_one();
  worker.join();
  std::printf("threads_cpp_probe: %ld units of work, t=%.6f\n", work, seconds());
  std::fflush(stdout);
  return 0;
}
