// legs IMU board: firmware for the ROBOTIS OpenCM9.04 (STM32F103) on the quadruped.
//
// On the USB port (CDC, the laptop's /dev/ttyACMn) the board is a DYNAMIXEL Protocol 2.0 device
// with ID 200 and its own control table (board_table.h, the same table robot/control_table.py
// defines): model number, firmware version, IMU mode, calibration status, packet error count, a
// sample counter (the heartbeat), gravity vector and gyro from the BNO055, and a ground-truth
// block that stays zero on the real robot. Every packet for other IDs is passed through to the
// servos' TTL bus (Serial1, direction pin 28) and their answers are relayed back unchanged, so the
// laptop reaches servos and board with one port and one protocol.
// The BNO055 is read over I2C (Wire) at 100 Hz, the rate of its fusion output.
#include <Arduino.h>
#include <Wire.h>

#include "bno055.h"
#include "board_table.h"
#include "dxl_device.h"

namespace {

const uint32_t IMU_PERIOD_US = 10000;  // 100 Hz
const int DXL_DIR_PIN = 28;            // OpenCM9.04: TTL bus half-duplex direction (high = transmit)
const int LED_PIN = 14;                // the board's user LED (BOARD_LED_PIN)
const uint32_t BAUD_BY_CODE[7] = {9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000};

class UsbSink : public legs::Sink {
 public:
  void write(const uint8_t* data, size_t n) override { Serial.write(data, n); }
};

class ServoBusSink : public legs::Sink {
 public:
  void write(const uint8_t* data, size_t n) override {
    digitalWrite(DXL_DIR_PIN, HIGH);
    Serial1.write(data, n);
    Serial1.flush();  // wait until the last bit is out before releasing the bus
    digitalWrite(DXL_DIR_PIN, LOW);
  }
};

UsbSink usb;
ServoBusSink servo_bus;
legs::BoardDevice device(usb, servo_bus);
legs::Bno055 imu;
uint32_t next_sample_us = 0;
uint8_t bus_baud_code = 0;

void start_servo_bus(uint8_t code) {
  if (code > 6) code = 3;
  Serial1.end();
  Serial1.begin(BAUD_BY_CODE[code]);
  bus_baud_code = code;
}

void sample_imu(uint32_t now_us) {
  legs::ImuSample s;
  if (!imu.present()) {
    device.set_imu_status(1);  // no IMU
    return;
  }
  if (!imu.read(s)) {
    device.set_imu_status(2);  // IMU error (I2C failure)
    return;
  }
  device.set_imu_status(s.system_status == 5 ? 0 : 2);  // SYS_STATUS 5 = fusion algorithm running
  device.imu_sample(s.gravity, s.gyro, s.calibration, now_us);
}

}  // namespace

void setup() {
  pinMode(DXL_DIR_PIN, OUTPUT);
  digitalWrite(DXL_DIR_PIN, LOW);
  pinMode(LED_PIN, OUTPUT);
  Serial.begin(1000000);  // USB CDC: the rate is nominal
  start_servo_bus(device.baud_rate_code());
  Wire.begin();
  Wire.setClock(400000);
  device.set_imu_status(imu.begin(device.imu_mode()) ? 0 : 1);
  next_sample_us = micros();
}

void loop() {
  const uint32_t now = micros();
  // laptop -> board (answered here) or servos (forwarded)
  while (Serial.available() > 0) device.feed((uint8_t)Serial.read(), micros());
  // servos -> laptop, byte for byte
  uint8_t chunk[64];
  size_t n = 0;
  while (Serial1.available() > 0 && n < sizeof(chunk)) chunk[n++] = (uint8_t)Serial1.read();
  if (n > 0) Serial.write(chunk, n);
  // settings written through the table
  if (device.imu_mode_changed() && imu.present()) imu.set_mode(device.imu_mode());
  if (device.baud_rate_code() != bus_baud_code) start_servo_bus(device.baud_rate_code());
  // 100 Hz IMU sampling on a fixed schedule (no drift)
  if ((int32_t)(now - next_sample_us) >= 0) {
    next_sample_us += IMU_PERIOD_US;
    if ((int32_t)(now - next_sample_us) > (int32_t)IMU_PERIOD_US) next_sample_us = now + IMU_PERIOD_US;  // fell behind
    sample_imu(now);
    digitalWrite(LED_PIN, (device.table()[legs::ADDR_SAMPLE_COUNTER] & 0x40) ? HIGH : LOW);  // ~1.5 Hz blink
  }
}
