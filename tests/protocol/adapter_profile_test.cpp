// SPDX-License-Identifier: MIT
#include "protocol/adapter_profile.hpp"

#include <gtest/gtest.h>

#include <cerrno>

namespace hil::protocol {
namespace {

TEST(AdapterProfileTest, GenericFollowsTheKernelFaultCodeGuide) {
  const AdapterProfile p{AdapterKind::kGeneric, 100'000};
  EXPECT_EQ(p.to_errno(I2cStatus::kOk), 0);
  EXPECT_EQ(p.to_errno(I2cStatus::kAddressNack), ENXIO);
  EXPECT_EQ(p.to_errno(I2cStatus::kDataNack), EIO);
  EXPECT_EQ(p.to_errno(I2cStatus::kTimeout), ETIMEDOUT);
  EXPECT_EQ(p.to_errno(I2cStatus::kUnsupported), EOPNOTSUPP);
  EXPECT_EQ(p.to_errno(I2cStatus::kBadLength), EPROTO);
  EXPECT_EQ(p.to_errno(I2cStatus::kPecError), EBADMSG);
  EXPECT_EQ(p.to_errno(I2cStatus::kArbitrationLost), EAGAIN);
  EXPECT_EQ(p.to_errno(I2cStatus::kBusError), EIO);
}

TEST(AdapterProfileTest, Bcm2835ReportsNacksAsEremoteio) {
  const AdapterProfile p{AdapterKind::kBcm2835, 100'000};
  EXPECT_EQ(p.to_errno(I2cStatus::kAddressNack), EREMOTEIO);
  EXPECT_EQ(p.to_errno(I2cStatus::kDataNack), EREMOTEIO);
  EXPECT_EQ(p.to_errno(I2cStatus::kTimeout), ETIMEDOUT);
  EXPECT_EQ(p.to_errno(I2cStatus::kUnsupported), EOPNOTSUPP);
}

TEST(AdapterProfileTest, FunctionalityIsI2cPlusSmbusEmulation) {
  // I2C (0x1) + SMBUS_PEC (0x8) + the SMBus bits 0x0EFF0000 (docs/references/devices.md §4.4).
  EXPECT_EQ(AdapterProfile{}.functionality(), 0x0EFF0009u);
  EXPECT_EQ(AdapterProfile{}.functionality() & funcs::kTenBitAddr, 0u);
  EXPECT_EQ(AdapterProfile{}.functionality() & funcs::kSmbusReadBlockData, 0u);
}

TEST(AdapterProfileTest, DefaultsAreTheRaspberryPiAt100kHz) {
  const AdapterProfile p;
  EXPECT_EQ(p.kind, AdapterKind::kBcm2835);
  EXPECT_EQ(p.clock_hz, 100'000u);
  EXPECT_EQ(AdapterProfile::parse_kind("generic"), AdapterKind::kGeneric);
  EXPECT_EQ(AdapterProfile::parse_kind("bcm2835"), AdapterKind::kBcm2835);
  EXPECT_EQ(AdapterProfile::parse_kind("i801"), std::nullopt);
}

TEST(AdapterProfileTest, ChecksRejectTenBitAndManglingEverywhere) {
  for (AdapterKind k : {AdapterKind::kGeneric, AdapterKind::kBcm2835}) {
    const AdapterProfile p{k, 100'000};
    const std::vector<I2cMessage> ten{{0x150, msg_flags::kTenBit, {1}}};
    EXPECT_EQ(p.check(ten), I2cStatus::kUnsupported);
    const std::vector<I2cMessage> nostart{{0x50, msg_flags::kNoStart, {1}}};
    EXPECT_EQ(p.check(nostart), I2cStatus::kUnsupported);
    const std::vector<I2cMessage> ok{{0x50, 0, {1}}, {0x50, msg_flags::kRead, {0}}};
    EXPECT_EQ(p.check(ok), I2cStatus::kOk);
  }
}

}  // namespace
}  // namespace hil::protocol
