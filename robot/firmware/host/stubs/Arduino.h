// Host stand-in for the Arduino core: just what the sketch uses, so the firmware compiles and runs
// on a PC (host_sim.cpp implements it with a virtual clock). Not the OpenCM9.04 core.
#pragma once

#include <stddef.h>
#include <stdint.h>

#define HIGH 1
#define LOW 0
#define OUTPUT 1
#define INPUT 0

uint32_t micros();
uint32_t millis();
void delay(uint32_t ms);
void delayMicroseconds(uint32_t us);
void pinMode(int pin, int mode);
void digitalWrite(int pin, int value);

class HostSerial {
 public:
  explicit HostSerial(int port) : port_(port) {}
  void begin(uint32_t baud);
  void end();
  int available();
  int read();
  size_t write(const uint8_t* data, size_t n);
  void flush();
  uint32_t baud() const { return baud_; }

 private:
  int port_;
  uint32_t baud_ = 0;
};

extern HostSerial Serial;   // USB CDC
extern HostSerial Serial1;  // DYNAMIXEL TTL bus
