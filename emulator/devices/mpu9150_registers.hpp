// SPDX-License-Identifier: MIT
// MPU-9150 register map (MPU-6050-class core). Sources: InvenSense RM-MPU-6000A-00 rev 4.2
// §3-§4 for documented registers and reset values; undocumented trims and DMP registers from
// driver use (docs/references/devices.md §2.2). Every register resets to 0x00 except PWR_MGMT_1 (0x40) and
// WHO_AM_I (0x68).
#pragma once

#include <array>
#include <cstdint>

#include "emulator/register_file.hpp"

namespace hil::emulator::mpu9150 {

inline constexpr std::uint8_t kSmplrtDiv = 0x19, kConfig = 0x1A, kGyroConfig = 0x1B,
                              kAccelConfig = 0x1C, kFifoEn = 0x23, kI2cMstCtrl = 0x24,
                              kI2cSlv4Di = 0x35, kI2cMstStatus = 0x36, kIntPinCfg = 0x37,
                              kIntEnable = 0x38, kDmpIntStatus = 0x39, kIntStatus = 0x3A,
                              kAccelXoutH = 0x3B, kTempOutH = 0x41, kGyroXoutH = 0x43,
                              kGyroZoutL = 0x48, kExtSensData00 = 0x49, kExtSensData23 = 0x60,
                              kMotDetectStatus = 0x61, kSignalPathReset = 0x68,
                              kUserCtrl = 0x6A, kPwrMgmt1 = 0x6B, kPwrMgmt2 = 0x6C,
                              kFifoCountH = 0x72, kFifoCountL = 0x73, kFifoRw = 0x74,
                              kWhoAmI = 0x75;
inline constexpr std::uint8_t kWhoAmIValue = 0x68;
inline constexpr std::uint8_t kPwrMgmt1Reset = 0x40;

// Fields used by the model.
inline constexpr Field kDlpfCfg{0, 3};          // CONFIG[2:0]
inline constexpr Field kFsSel{3, 2};            // GYRO_CONFIG[4:3]
inline constexpr Field kAfsSel{3, 2};           // ACCEL_CONFIG[4:3]
inline constexpr Field kI2cBypassEn{1, 1};      // INT_PIN_CFG[1]
inline constexpr Field kIntRdClear{4, 1};       // INT_PIN_CFG[4]
inline constexpr Field kDataRdyInt{0, 1};       // INT_STATUS[0]
inline constexpr Field kI2cMstEn{5, 1};         // USER_CTRL[5]
inline constexpr Field kUserCtrlResets{0, 4};   // USER_CTRL[3:0]: DMP/FIFO/I2C_MST/SIG_COND reset
inline constexpr Field kDeviceReset{7, 1};      // PWR_MGMT_1[7]
inline constexpr Field kSleep{6, 1};            // PWR_MGMT_1[6]
inline constexpr Field kCycle{5, 1};            // PWR_MGMT_1[5]
inline constexpr Field kTempDis{3, 1};          // PWR_MGMT_1[3]
inline constexpr Field kClkSel{0, 3};           // PWR_MGMT_1[2:0]
inline constexpr Field kLpWakeCtrl{6, 2};       // PWR_MGMT_2[7:6]
inline constexpr Field kFifoEnable{6, 1};       // USER_CTRL[6] FIFO_EN
inline constexpr Field kFifoReset{2, 1};        // USER_CTRL[2]
inline constexpr Field kSlv3FifoEn{5, 1};       // I2C_MST_CTRL[5]
inline constexpr std::uint8_t kFifoOflowInt = 0x10, kI2cMstInt = 0x08;  // INT_STATUS bits
inline constexpr std::uint8_t kSlvEn = 0x80, kSlvByteSw = 0x40, kSlvRegDis = 0x20, kSlvGrp = 0x10;  // I2C_SLVx_CTRL
inline constexpr std::uint8_t kI2cSlv0Addr = 0x25, kI2cSlv4Addr = 0x31, kI2cSlv4Do = 0x33, kI2cSlv4Ctrl = 0x34,
                              kI2cSlv0Do = 0x63, kI2cMstDelayCtrl = 0x67;
inline constexpr std::uint8_t kSlv4Done = 0x40, kSlv4Nack = 0x10;  // I2C_MST_STATUS
static_assert(kAfsSel.set(0x00, 3) == 0x18);
static_assert(kSleep.get(kPwrMgmt1Reset) == 1);

namespace detail {
constexpr RegisterSpec rw(std::uint8_t a, const char* n, std::uint8_t mask = 0xFF) {
  return RegisterSpec{.address = a, .name = n, .reset_value = 0, .access = Access::kReadWrite,
                      .writable_mask = mask};
}
constexpr RegisterSpec ro(std::uint8_t a, const char* n, std::uint8_t reset = 0) {
  return RegisterSpec{.address = a, .name = n, .reset_value = reset, .access = Access::kReadOnly,
                      .writable_mask = 0};
}
}  // namespace detail

// FIFO and the auxiliary I2C master have behaviour (mpu9150.cpp); motion detection, DLPF
// dynamics, noise and factory trims are not modelled yet: TODO(#4).
inline constexpr std::array kRegisters{
    detail::rw(0x00, "XG_OFFS_TC"), detail::rw(0x01, "YG_OFFS_TC"), detail::rw(0x02, "ZG_OFFS_TC"),
    detail::rw(0x03, "X_FINE_GAIN"), detail::rw(0x04, "Y_FINE_GAIN"), detail::rw(0x05, "Z_FINE_GAIN"),
    detail::rw(0x06, "XA_OFFS_H"), detail::rw(0x07, "XA_OFFS_L"), detail::rw(0x08, "YA_OFFS_H"),
    detail::rw(0x09, "YA_OFFS_L"), detail::rw(0x0A, "ZA_OFFS_H"), detail::rw(0x0B, "ZA_OFFS_L"),
    detail::rw(0x0D, "SELF_TEST_X"), detail::rw(0x0E, "SELF_TEST_Y"), detail::rw(0x0F, "SELF_TEST_Z"),
    detail::rw(0x10, "SELF_TEST_A", 0x3F),
    detail::rw(0x13, "XG_OFFS_USRH"), detail::rw(0x14, "XG_OFFS_USRL"), detail::rw(0x15, "YG_OFFS_USRH"),
    detail::rw(0x16, "YG_OFFS_USRL"), detail::rw(0x17, "ZG_OFFS_USRH"), detail::rw(0x18, "ZG_OFFS_USRL"),
    detail::rw(0x19, "SMPLRT_DIV"), detail::rw(0x1A, "CONFIG", 0x3F),
    detail::rw(0x1B, "GYRO_CONFIG", 0xF8), detail::rw(0x1C, "ACCEL_CONFIG", 0xFF),
    detail::rw(0x1D, "FF_THR"), detail::rw(0x1E, "FF_DUR"), detail::rw(0x1F, "MOT_THR"),
    detail::rw(0x20, "MOT_DUR"), detail::rw(0x21, "ZRMOT_THR"), detail::rw(0x22, "ZRMOT_DUR"),
    detail::rw(0x23, "FIFO_EN"), detail::rw(0x24, "I2C_MST_CTRL"),
    detail::rw(0x25, "I2C_SLV0_ADDR"), detail::rw(0x26, "I2C_SLV0_REG"), detail::rw(0x27, "I2C_SLV0_CTRL"),
    detail::rw(0x28, "I2C_SLV1_ADDR"), detail::rw(0x29, "I2C_SLV1_REG"), detail::rw(0x2A, "I2C_SLV1_CTRL"),
    detail::rw(0x2B, "I2C_SLV2_ADDR"), detail::rw(0x2C, "I2C_SLV2_REG"), detail::rw(0x2D, "I2C_SLV2_CTRL"),
    detail::rw(0x2E, "I2C_SLV3_ADDR"), detail::rw(0x2F, "I2C_SLV3_REG"), detail::rw(0x30, "I2C_SLV3_CTRL"),
    detail::rw(0x31, "I2C_SLV4_ADDR"), detail::rw(0x32, "I2C_SLV4_REG"), detail::rw(0x33, "I2C_SLV4_DO"),
    detail::rw(0x34, "I2C_SLV4_CTRL"), detail::ro(0x35, "I2C_SLV4_DI"), detail::ro(0x36, "I2C_MST_STATUS"),
    detail::rw(0x37, "INT_PIN_CFG", 0xFE), detail::rw(0x38, "INT_ENABLE", 0xFB),
    detail::ro(0x39, "DMP_INT_STATUS"), detail::ro(0x3A, "INT_STATUS"),
    detail::ro(0x3B, "ACCEL_XOUT_H"), detail::ro(0x3C, "ACCEL_XOUT_L"),
    detail::ro(0x3D, "ACCEL_YOUT_H"), detail::ro(0x3E, "ACCEL_YOUT_L"),
    detail::ro(0x3F, "ACCEL_ZOUT_H"), detail::ro(0x40, "ACCEL_ZOUT_L"),
    detail::ro(0x41, "TEMP_OUT_H"), detail::ro(0x42, "TEMP_OUT_L"),
    detail::ro(0x43, "GYRO_XOUT_H"), detail::ro(0x44, "GYRO_XOUT_L"),
    detail::ro(0x45, "GYRO_YOUT_H"), detail::ro(0x46, "GYRO_YOUT_L"),
    detail::ro(0x47, "GYRO_ZOUT_H"), detail::ro(0x48, "GYRO_ZOUT_L"),
    detail::ro(0x49, "EXT_SENS_DATA_00"), detail::ro(0x4A, "EXT_SENS_DATA_01"),
    detail::ro(0x4B, "EXT_SENS_DATA_02"), detail::ro(0x4C, "EXT_SENS_DATA_03"),
    detail::ro(0x4D, "EXT_SENS_DATA_04"), detail::ro(0x4E, "EXT_SENS_DATA_05"),
    detail::ro(0x4F, "EXT_SENS_DATA_06"), detail::ro(0x50, "EXT_SENS_DATA_07"),
    detail::ro(0x51, "EXT_SENS_DATA_08"), detail::ro(0x52, "EXT_SENS_DATA_09"),
    detail::ro(0x53, "EXT_SENS_DATA_10"), detail::ro(0x54, "EXT_SENS_DATA_11"),
    detail::ro(0x55, "EXT_SENS_DATA_12"), detail::ro(0x56, "EXT_SENS_DATA_13"),
    detail::ro(0x57, "EXT_SENS_DATA_14"), detail::ro(0x58, "EXT_SENS_DATA_15"),
    detail::ro(0x59, "EXT_SENS_DATA_16"), detail::ro(0x5A, "EXT_SENS_DATA_17"),
    detail::ro(0x5B, "EXT_SENS_DATA_18"), detail::ro(0x5C, "EXT_SENS_DATA_19"),
    detail::ro(0x5D, "EXT_SENS_DATA_20"), detail::ro(0x5E, "EXT_SENS_DATA_21"),
    detail::ro(0x5F, "EXT_SENS_DATA_22"), detail::ro(0x60, "EXT_SENS_DATA_23"),
    detail::ro(0x61, "MOT_DETECT_STATUS"),
    detail::rw(0x63, "I2C_SLV0_DO"), detail::rw(0x64, "I2C_SLV1_DO"), detail::rw(0x65, "I2C_SLV2_DO"),
    detail::rw(0x66, "I2C_SLV3_DO"), detail::rw(0x67, "I2C_MST_DELAY_CTRL", 0x9F),
    RegisterSpec{.address = 0x68, .name = "SIGNAL_PATH_RESET", .reset_value = 0,
                 .access = Access::kWriteOnly, .writable_mask = 0x07},
    detail::rw(0x69, "MOT_DETECT_CTRL", 0x3F), detail::rw(0x6A, "USER_CTRL", 0xEF),
    RegisterSpec{.address = 0x6B, .name = "PWR_MGMT_1", .reset_value = kPwrMgmt1Reset,
                 .access = Access::kReadWrite, .writable_mask = 0xEF},
    detail::rw(0x6C, "PWR_MGMT_2"), detail::rw(0x6D, "BANK_SEL"), detail::rw(0x6E, "MEM_START_ADDR"),
    detail::rw(0x6F, "MEM_R_W"), detail::rw(0x70, "DMP_CFG_1"), detail::rw(0x71, "DMP_CFG_2"),
    detail::ro(0x72, "FIFO_COUNTH"), detail::ro(0x73, "FIFO_COUNTL"), detail::rw(0x74, "FIFO_R_W"),
    detail::ro(0x75, "WHO_AM_I", kWhoAmIValue),
};

}  // namespace hil::emulator::mpu9150
