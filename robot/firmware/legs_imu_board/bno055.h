// BNO055 over I2C (Arduino Wire): fusion mode, gravity vector, gyro, calibration status.
#pragma once

#include <stdint.h>

namespace legs {

const uint8_t BNO055_ADDRESS_A = 0x28;  // COM3 low
const uint8_t BNO055_ADDRESS_B = 0x29;  // COM3 high (Adafruit's board: ADR pin)

struct ImuSample {
  int16_t gravity[3];  // 0.01 m/s^2 (UNIT_SEL accel m/s^2): reads +9.81 along the axis pointing up
  int16_t gyro[3];     // 1/900 rad/s (UNIT_SEL gyro rad/s)
  uint8_t calibration; // CALIB_STAT
  uint8_t system_status;
};

class Bno055 {
 public:
  // Probe 0x28 then 0x29, reset, set units (m/s^2, rad/s), axis mapping and the fusion mode.
  bool begin(uint8_t mode);
  bool set_mode(uint8_t mode);
  // One sample: gyro 0x14..0x19, gravity 0x2E..0x33, CALIB_STAT 0x35 (two burst reads).
  bool read(ImuSample& out);
  bool present() const { return address_ != 0; }

 private:
  bool write8(uint8_t reg, uint8_t value);
  bool read_bytes(uint8_t reg, uint8_t* out, uint8_t n);
  uint8_t address_ = 0;
};

}  // namespace legs
