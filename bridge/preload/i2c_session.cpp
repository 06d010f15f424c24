// SPDX-License-Identifier: MIT
#include "bridge/preload/i2c_session.hpp"

#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>

#include "bridge/preload/user_memory.hpp"
#include "bridge/real_libc.hpp"
#include "protocol/smbus.hpp"

namespace hil::bridge {

namespace wire = protocol::wire;
using protocol::I2cMessage;
using protocol::I2cStatus;

namespace {

void report(const std::string& message) {
  const std::string line = "hil-bridge: " + message + "\n";
  ::syscall(SYS_write, STDERR_FILENO, line.data(), line.size());  // not through our write()
}

}  // namespace

int Link::transfer(std::uint8_t bus, const protocol::AdapterProfile& profile,
                   std::vector<I2cMessage>& messages, std::chrono::milliseconds timeout,
                   I2cStatus* status_out) {
  const std::int64_t start = real::monotonic_ns();
  wire::Frame reply;
  std::string error;
  int rc = 0;
  {
    std::lock_guard lock(mutex_);
    wire::Frame request{0, wire::I2cTransfer{bus, std::move(messages), wire::kServerClock}};
    rc = transport_.call(request, reply, timeout, error);
    messages = std::move(std::get<wire::I2cTransfer>(request.body).messages);
    if (rc != 0) {
      // One line per outage, not one per call.
      if (!reported_ || error != last_error_) report(error);
      reported_ = true;
      last_error_ = error;
      return rc == ETIMEDOUT ? ETIMEDOUT : EIO;
    }
    reported_ = false;
  }
  if (const auto* e = std::get_if<wire::ErrorReply>(&reply.body)) {
    report("emulator refused the transfer: " + e->message);
    return e->code != 0 ? e->code : EIO;
  }
  const auto* r = std::get_if<wire::I2cReply>(&reply.body);
  if (r == nullptr) return EIO;
  // Wall-clock mode: hold the reply until its completion time. (In virtual time the transport
  // has charged hold_ns to the controller's clock and cleared it.)
  if (r->hold_ns > 0) real::hold_until(start + static_cast<std::int64_t>(r->hold_ns));
  if (status_out != nullptr) *status_out = r->status;
  if (r->status != I2cStatus::kOk) return profile.to_errno(r->status);
  std::size_t k = 0;
  for (I2cMessage& m : messages) {
    if (!m.is_read()) continue;
    if (k >= r->read_data.size()) return EIO;
    m.data = r->read_data[k++];
  }
  return 0;
}

std::chrono::milliseconds I2cSession::timeout() const {
  return std::chrono::milliseconds(std::max<unsigned long>(timeout_10ms_, 1) * 10);
}

long I2cSession::ioctl(unsigned long request, unsigned long arg, user::Memory& memory) {
  std::lock_guard lock(mutex_);
  switch (request) {
    case I2C_SLAVE:
    case I2C_SLAVE_FORCE:
      // No kernel driver is bound to emulated addresses, so I2C_SLAVE never sees EBUSY here.
      if (arg > 0x3FF || (!tenbit_ && arg > 0x7F)) return -EINVAL;
      address_ = static_cast<std::uint16_t>(arg);
      return 0;
    case I2C_TENBIT:
      tenbit_ = arg != 0;
      return 0;
    case I2C_PEC:
      pec_ = arg != 0;
      return 0;
    case I2C_RETRIES:
      if (arg > INT_MAX) return -EINVAL;
      retries_ = arg;
      return 0;
    case I2C_TIMEOUT:
      if (arg > INT_MAX) return -EINVAL;
      timeout_10ms_ = arg;
      return 0;
    case I2C_FUNCS: {
      const unsigned long funcs = profile_.functionality();
      return memory.write(reinterpret_cast<void*>(arg), &funcs, sizeof(funcs)) ? 0 : -EFAULT;
    }
    case I2C_RDWR:
      return rdwr(arg, memory);
    case I2C_SMBUS:
      return smbus(arg, memory);
    default:
      return -ENOTTY;
  }
}

long I2cSession::rdwr(unsigned long arg, user::Memory& memory) {
  // As i2cdev_ioctl_rdwr: the argument, the msgs array and every buffer are copied in first (an
  // unreadable one is EFAULT before any traffic); read data is copied out after the transfer
  // (an unwritable buffer is EFAULT then). The msgs array itself is never written back.
  i2c_rdwr_ioctl_data data{};
  if (!memory.read(&data, reinterpret_cast<const void*>(arg), sizeof(data))) return -EFAULT;
  if (data.msgs == nullptr || data.nmsgs == 0) return -EINVAL;
  if (data.nmsgs > I2C_RDWR_IOCTL_MAX_MSGS) return -EINVAL;
  std::vector<i2c_msg> msgs(data.nmsgs);
  if (!memory.read(msgs.data(), data.msgs, data.nmsgs * sizeof(i2c_msg))) return -EFAULT;
  std::vector<I2cMessage> messages(data.nmsgs);
  for (std::uint32_t i = 0; i < data.nmsgs; ++i) {
    const i2c_msg& m = msgs[i];
    if (m.len > protocol::kMaxMessageLength) return -EINVAL;
    I2cMessage& out = messages[i];
    out.address = m.addr;
    out.flags = m.flags;
    std::vector<std::uint8_t> buf(m.len);
    if (m.len > 0 && !memory.read(buf.data(), m.buf, m.len)) return -EFAULT;
    if ((m.flags & I2C_M_RECV_LEN) != 0) {
      if ((m.flags & I2C_M_RD) == 0 || m.len == 0 || buf[0] < 1 ||
          m.len < buf[0] + protocol::kSmbusBlockMax) {
        return -EINVAL;
      }
      out.data.assign(buf[0], 0);
    } else if ((m.flags & I2C_M_RD) != 0) {
      out.data.assign(m.len, 0);
    } else {
      out.data = std::move(buf);
    }
  }
  const int rc = link_.transfer(bus_, profile_, messages, timeout());
  if (rc != 0) return -rc;
  // Success: copy read data back (on failure nothing is copied, like i2c-dev).
  for (std::uint32_t i = 0; i < data.nmsgs; ++i) {
    const i2c_msg& m = msgs[i];
    if ((m.flags & I2C_M_RD) == 0) continue;
    const auto& d = messages[i].data;
    const std::size_t n =
        std::min<std::size_t>(d.size(), (m.flags & I2C_M_RECV_LEN) ? d.size() : m.len);
    if (!memory.write(m.buf, d.data(), n)) return -EFAULT;
  }
  return static_cast<long>(data.nmsgs);
}

long I2cSession::smbus(unsigned long arg, user::Memory& memory) {
  i2c_smbus_ioctl_data args{};
  if (!memory.read(&args, reinterpret_cast<const void*>(arg), sizeof(args))) return -EFAULT;
  if (args.size > I2C_SMBUS_I2C_BLOCK_DATA) return -EINVAL;
  if (args.read_write != I2C_SMBUS_READ && args.read_write != I2C_SMBUS_WRITE) return -EINVAL;
  auto size = static_cast<protocol::SmbusSize>(args.size);
  const bool needs_data =
      !(size == protocol::SmbusSize::kQuick ||
        (size == protocol::SmbusSize::kByte && args.read_write == I2C_SMBUS_WRITE));
  if (needs_data && args.data == nullptr) return -EINVAL;

  protocol::SmbusData data{};
  std::size_t data_size = sizeof(data);
  if (size == protocol::SmbusSize::kByte || size == protocol::SmbusSize::kByteData)
    data_size = 1;
  else if (size == protocol::SmbusSize::kWordData || size == protocol::SmbusSize::kProcCall)
    data_size = 2;
  const bool copy_in =
      size == protocol::SmbusSize::kProcCall || size == protocol::SmbusSize::kBlockProcCall ||
      size == protocol::SmbusSize::kI2cBlockData || args.read_write == I2C_SMBUS_WRITE;
  if (needs_data && copy_in && !memory.read(data.data(), args.data, data_size)) return -EFAULT;
  if (size == protocol::SmbusSize::kI2cBlockBroken) {
    size = protocol::SmbusSize::kI2cBlockData;
    if (args.read_write == I2C_SMBUS_READ) data[0] = protocol::kSmbusBlockMax;
  }

  protocol::SmbusRequest request;
  request.address = address_;
  request.address_flags = tenbit_ ? protocol::msg_flags::kTenBit : 0;
  request.read_write = args.read_write;
  request.command = args.command;
  request.size = size;
  request.pec = pec_;
  protocol::SmbusPlan plan = protocol::smbus_plan(request, data);
  if (plan.error != 0) return -plan.error;
  const int rc = link_.transfer(bus_, profile_, plan.messages, timeout());
  if (rc != 0) return -rc;
  const I2cStatus finish = protocol::smbus_finish(request, plan.messages, data);
  if (finish != I2cStatus::kOk) return -profile_.to_errno(finish);
  const bool copy_out = size == protocol::SmbusSize::kProcCall ||
                        size == protocol::SmbusSize::kBlockProcCall ||
                        args.read_write == I2C_SMBUS_READ;
  if (needs_data && copy_out && !memory.write(args.data, data.data(), data_size)) return -EFAULT;
  return 0;
}

long I2cSession::read(void* buf, std::size_t count, user::Memory& memory) {
  count = std::min(count, protocol::kMaxMessageLength);  // i2c-dev clips to 8192
  std::uint16_t address = 0;
  std::uint16_t flags = protocol::msg_flags::kRead;
  {
    std::lock_guard lock(mutex_);
    address = address_;
    if (tenbit_) flags |= protocol::msg_flags::kTenBit;
  }
  std::vector<I2cMessage> messages{{address, flags, std::vector<std::uint8_t>(count)}};
  const int rc = link_.transfer(bus_, profile_, messages, timeout());
  if (rc != 0) return -rc;
  // i2cdev_read copies out after the transfer: an unwritable buffer is EFAULT then.
  if (!memory.write(buf, messages[0].data.data(), count)) return -EFAULT;
  return static_cast<long>(count);
}

long I2cSession::write(const void* buf, std::size_t count, user::Memory& memory) {
  count = std::min(count, protocol::kMaxMessageLength);
  std::uint16_t address = 0;
  std::uint16_t flags = 0;
  {
    std::lock_guard lock(mutex_);
    address = address_;
    if (tenbit_) flags |= protocol::msg_flags::kTenBit;
  }
  std::vector<std::uint8_t> bytes(count);
  if (!memory.read(bytes.data(), buf, count)) return -EFAULT;  // i2cdev_write: memdup_user first
  std::vector<I2cMessage> messages{{address, flags, std::move(bytes)}};
  const int rc = link_.transfer(bus_, profile_, messages, timeout());
  if (rc != 0) return -rc;
  return static_cast<long>(count);
}

}  // namespace hil::bridge
