// Runs the board firmware (legs_imu_board.ino, unchanged) on a PC for tests:
//   host_sim [--feed-after-ms MS] [--run-ms MS] [--no-imu] [--gravity X Y Z] [--gyro X Y Z] BUS_OUT
// Instruction bytes for the board come from stdin (delivered at --feed-after-ms of virtual time);
// what the board sends to the laptop goes to stdout, what it forwards to the servo bus to BUS_OUT.
// The I2C bus holds a simulated BNO055 (chip id, modes, units, gravity/gyro registers).
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <vector>

#include "Arduino.h"
#include "Wire.h"

static uint64_t clock_us = 0;
uint32_t micros() { return (uint32_t)clock_us; }
uint32_t millis() { return (uint32_t)(clock_us / 1000); }
void delay(uint32_t ms) { clock_us += 1000ull * ms; }
void delayMicroseconds(uint32_t us) { clock_us += us; }
void pinMode(int, int) {}
void digitalWrite(int, int) {}

static std::vector<uint8_t> usb_rx, usb_tx, bus_tx;
static size_t usb_rx_pos = 0;
static bool feed_open = false;

void HostSerial::begin(uint32_t baud) { baud_ = baud; }
void HostSerial::end() {}
int HostSerial::available() { return port_ == 0 && feed_open ? (int)(usb_rx.size() - usb_rx_pos) : 0; }
int HostSerial::read() { return available() > 0 ? usb_rx[usb_rx_pos++] : -1; }
size_t HostSerial::write(const uint8_t* data, size_t n) {
  std::vector<uint8_t>& out = port_ == 0 ? usb_tx : bus_tx;
  out.insert(out.end(), data, data + n);
  return n;
}
void HostSerial::flush() {}
HostSerial Serial(0);
HostSerial Serial1(1);

// --- simulated BNO055 on I2C address 0x28 ---
static uint8_t bno[128];
static bool bno_present = true;
static uint8_t i2c_addr = 0, i2c_reg = 0;
static std::vector<uint8_t> i2c_tx;
static size_t rd_pos = 0, rd_len = 0;

static void bno_reset() {
  memset(bno, 0, sizeof(bno));
  bno[0x00] = 0xA0;  // CHIP_ID
  bno[0x41] = 0x24;  // AXIS_MAP_CONFIG default
  bno[0x39] = 0;     // SYS_STATUS idle (config mode)
}

static void bno_store(uint8_t reg, uint8_t value) {
  if (reg == 0x3F && (value & 0x20)) { bno_reset(); return; }
  bno[reg & 0x7F] = value;
  if (reg == 0x3D) bno[0x39] = (value == 0x08 || value == 0x0C) ? 5 : 0;  // fusion running in a fusion mode
}

void TwoWire::begin() {}
void TwoWire::setClock(uint32_t) {}
void TwoWire::beginTransmission(uint8_t address) { i2c_addr = address; i2c_tx.clear(); }
size_t TwoWire::write(uint8_t byte) { i2c_tx.push_back(byte); return 1; }
uint8_t TwoWire::endTransmission() {
  if (!bno_present || i2c_addr != 0x28) return 2;  // address NACK
  if (!i2c_tx.empty()) i2c_reg = i2c_tx[0];
  for (size_t k = 1; k < i2c_tx.size(); ++k) bno_store((uint8_t)(i2c_reg + k - 1), i2c_tx[k]);
  return 0;
}
uint8_t TwoWire::requestFrom(uint8_t address, uint8_t n) {
  if (!bno_present || address != 0x28) return 0;
  rd_pos = i2c_reg; rd_len = n;
  return n;
}
int TwoWire::read() { return rd_len-- > 0 ? bno[(rd_pos++) & 0x7F] : -1; }
TwoWire Wire;

static void put16(uint8_t reg, int v) { bno[reg] = (uint8_t)(v & 0xFF); bno[reg + 1] = (uint8_t)((v >> 8) & 0xFF); }

// the sketch
void setup();
void loop();

int main(int argc, char** argv) {
  long feed_after_ms = 0, run_ms = 100;
  int gravity[3] = {0, 0, 981}, gyro[3] = {0, 0, 0};
  const char* bus_out = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--feed-after-ms") && i + 1 < argc) feed_after_ms = atol(argv[++i]);
    else if (!strcmp(argv[i], "--run-ms") && i + 1 < argc) run_ms = atol(argv[++i]);
    else if (!strcmp(argv[i], "--no-imu")) bno_present = false;
    else if (!strcmp(argv[i], "--gravity") && i + 3 < argc) for (int k = 0; k < 3; ++k) gravity[k] = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--gyro") && i + 3 < argc) for (int k = 0; k < 3; ++k) gyro[k] = atoi(argv[++i]);
    else bus_out = argv[i];
  }
  int c;
  while ((c = getchar()) != EOF) usb_rx.push_back((uint8_t)c);
  bno_reset();
  setup();
  const uint64_t t0 = clock_us;
  while (clock_us - t0 < 1000ull * (uint64_t)run_ms) {
    // the sensor's data registers: only meaningful in a fusion mode
    if (bno[0x3D] == 0x08 || bno[0x3D] == 0x0C) {
      for (int k = 0; k < 3; ++k) { put16((uint8_t)(0x2E + 2 * k), gravity[k]); put16((uint8_t)(0x14 + 2 * k), gyro[k]); }
      bno[0x35] = 0xF0;  // CALIB_STAT: system and gyro calibrated
    }
    feed_open = clock_us - t0 >= 1000ull * (uint64_t)feed_after_ms;
    loop();
    clock_us += 100;  // 10 kHz loop
  }
  fwrite(usb_tx.data(), 1, usb_tx.size(), stdout);
  if (bus_out) {
    FILE* f = fopen(bus_out, "wb");
    if (!f) return 1;
    fwrite(bus_tx.data(), 1, bus_tx.size(), f);
    fclose(f);
  }
  return 0;
}
