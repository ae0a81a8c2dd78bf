// Host stand-in for Arduino's Wire (I2C master); host_sim.cpp puts a simulated BNO055 behind it.
#pragma once

#include <stddef.h>
#include <stdint.h>

class TwoWire {
 public:
  void begin();
  void setClock(uint32_t hz);
  void beginTransmission(uint8_t address);
  size_t write(uint8_t byte);
  uint8_t endTransmission();
  uint8_t requestFrom(uint8_t address, uint8_t n);
  int read();
};

extern TwoWire Wire;
