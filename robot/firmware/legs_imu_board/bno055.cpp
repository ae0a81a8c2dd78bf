// BNO055 register access (datasheet section 4): page 0 registers only.
#include "bno055.h"

#include <Arduino.h>
#include <Wire.h>

namespace legs {

namespace {
const uint8_t REG_CHIP_ID = 0x00, CHIP_ID = 0xA0;
const uint8_t REG_GYR_DATA = 0x14, REG_GRV_DATA = 0x2E, REG_CALIB_STAT = 0x35, REG_SYS_STATUS = 0x39;
const uint8_t REG_UNIT_SEL = 0x3B, REG_OPR_MODE = 0x3D, REG_PWR_MODE = 0x3E, REG_SYS_TRIGGER = 0x3F;
const uint8_t REG_AXIS_MAP_CONFIG = 0x41, REG_AXIS_MAP_SIGN = 0x42, REG_PAGE_ID = 0x07;
const uint8_t MODE_CONFIG = 0x00;
// Mounting: the chip's axes are the robot's (x forward, y left, z up) with the board flat, chip up.
// Change these two (datasheet 3.4, P0..P7 placements) if the board is mounted otherwise.
const uint8_t AXIS_MAP_CONFIG = 0x24, AXIS_MAP_SIGN = 0x00;
const uint8_t UNITS = 0x02;  // accel/gravity m/s^2 (bit0 = 0), gyro rad/s (bit1 = 1), Celsius, Windows orientation

int16_t le16(const uint8_t* p) { return (int16_t)(p[0] | (p[1] << 8)); }
}  // namespace

bool Bno055::write8(uint8_t reg, uint8_t value) {
  Wire.beginTransmission(address_);
  Wire.write(reg);
  Wire.write(value);
  return Wire.endTransmission() == 0;
}

bool Bno055::read_bytes(uint8_t reg, uint8_t* out, uint8_t n) {
  Wire.beginTransmission(address_);
  Wire.write(reg);
  if (Wire.endTransmission() != 0) return false;
  if (Wire.requestFrom(address_, n) != n) return false;
  for (uint8_t i = 0; i < n; ++i) out[i] = (uint8_t)Wire.read();
  return true;
}

bool Bno055::set_mode(uint8_t mode) {
  if (!write8(REG_OPR_MODE, MODE_CONFIG)) return false;
  delay(25);  // any mode -> config: 19 ms
  if (!write8(REG_OPR_MODE, mode)) return false;
  delay(10);  // config -> fusion mode: 7 ms
  return true;
}

bool Bno055::begin(uint8_t mode) {
  const uint8_t candidates[2] = {BNO055_ADDRESS_A, BNO055_ADDRESS_B};
  address_ = 0;
  for (uint8_t k = 0; k < 2 && address_ == 0; ++k) {
    address_ = candidates[k];
    uint8_t id = 0;
    if (!read_bytes(REG_CHIP_ID, &id, 1) || id != CHIP_ID) address_ = 0;
  }
  if (address_ == 0) return false;
  write8(REG_OPR_MODE, MODE_CONFIG);
  delay(25);
  write8(REG_SYS_TRIGGER, 0x20);  // reset
  delay(650);                     // power-on reset time
  uint8_t id = 0;
  for (int tries = 0; tries < 50 && !(read_bytes(REG_CHIP_ID, &id, 1) && id == CHIP_ID); ++tries) delay(10);
  if (id != CHIP_ID) { address_ = 0; return false; }
  bool ok = write8(REG_PAGE_ID, 0) && write8(REG_PWR_MODE, 0x00) && write8(REG_UNIT_SEL, UNITS) &&
            write8(REG_AXIS_MAP_CONFIG, AXIS_MAP_CONFIG) && write8(REG_AXIS_MAP_SIGN, AXIS_MAP_SIGN) &&
            write8(REG_SYS_TRIGGER, 0x00);
  return ok && set_mode(mode);
}

bool Bno055::read(ImuSample& out) {
  uint8_t gyro[6], grav[6], calib = 0, status = 0;
  if (!read_bytes(REG_GYR_DATA, gyro, 6) || !read_bytes(REG_GRV_DATA, grav, 6)) return false;
  if (!read_bytes(REG_CALIB_STAT, &calib, 1) || !read_bytes(REG_SYS_STATUS, &status, 1)) return false;
  for (int k = 0; k < 3; ++k) {
    out.gyro[k] = le16(gyro + 2 * k);
    out.gravity[k] = le16(grav + 2 * k);
  }
  out.calibration = calib;
  out.system_status = status;
  return true;
}

}  // namespace legs
