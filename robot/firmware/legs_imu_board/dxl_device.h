// DYNAMIXEL Protocol 2.0 device of the IMU board, independent of the Arduino core (host-testable).
//
// Instruction packets from the laptop (USB) are parsed byte by byte (header FF FF FD 00, CRC-16
// with polynomial 0x8005, byte stuffing FF FF FD -> FF FF FD FD). Packets for the board's ID are
// answered from its control table (board_table.h): ping, read, write; its slice of a sync write is
// applied. Every packet not only for the board (other IDs, broadcast) is forwarded to the servo
// bus byte for byte, as received; the sketch relays the servos' answers back to USB unchanged.
// A broadcast ping is answered by the board first, then forwarded. Sync, fast sync and bulk reads
// are forwarded without the board taking part: the runtime reads the board with a Read.
// Packets with a bad CRC or length are dropped and counted (Packet Error Count), never acted on.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "board_table.h"

namespace legs {

enum Instruction : uint8_t {
  INST_PING = 0x01, INST_READ = 0x02, INST_WRITE = 0x03, INST_REG_WRITE = 0x04, INST_ACTION = 0x05,
  INST_FACTORY_RESET = 0x06, INST_REBOOT = 0x08, INST_CLEAR = 0x10, INST_STATUS = 0x55,
  INST_SYNC_READ = 0x82, INST_SYNC_WRITE = 0x83, INST_FAST_SYNC_READ = 0x8A, INST_BULK_READ = 0x92,
  INST_BULK_WRITE = 0x93, INST_FAST_BULK_READ = 0x9A
};

enum Error : uint8_t {
  ERR_NONE = 0x00, ERR_RESULT_FAIL = 0x01, ERR_INSTRUCTION = 0x02, ERR_CRC = 0x03, ERR_DATA_RANGE = 0x04,
  ERR_DATA_LENGTH = 0x05, ERR_DATA_LIMIT = 0x06, ERR_ACCESS = 0x07
};

const uint8_t BROADCAST_ID = 0xFE;
const uint16_t MAX_PACKET_BYTES = 1024;  // whole raw packet, header to CRC
const uint32_t PACKET_GAP_US = 20000;    // a packet whose bytes pause this long is dropped

// Item addresses and sizes, from the table list.
#define LEGS_ITEM_ENUM(ident, name, address, size, access, memory, deflt, sgn) \
  ADDR_##ident = address, SIZE_##ident = size,
enum Item : uint16_t { LEGS_BOARD_TABLE(LEGS_ITEM_ENUM) ITEM_ENUM_END = 0 };
#undef LEGS_ITEM_ENUM

uint16_t crc16(uint16_t crc, const uint8_t* data, size_t n);

// Where bytes go: the USB link to the laptop, or the servo bus.
class Sink {
 public:
  virtual void write(const uint8_t* data, size_t n) = 0;
  virtual ~Sink() {}
};

class BoardDevice {
 public:
  BoardDevice(Sink& host, Sink& bus);

  // Table at its defaults (every item's default from board_table.h).
  void reset_table();
  // Feed one byte received from USB (now_us: a microsecond clock, for dropping stalled packets).
  void feed(uint8_t byte, uint32_t now_us);

  // A new BNO055 sample: gravity in 0.01 m/s^2, gyro in 1/900 rad/s, CALIB_STAT, time in us.
  void imu_sample(const int16_t gravity[3], const int16_t gyro[3], uint8_t calibration, uint32_t time_us);
  void set_imu_status(uint8_t status);

  uint8_t id() const { return table_[ADDR_ID]; }
  uint8_t imu_mode() const { return table_[ADDR_IMU_MODE]; }
  uint8_t baud_rate_code() const { return table_[ADDR_BAUD_RATE]; }
  uint16_t return_delay_us() const { return (uint16_t)(2u * table_[ADDR_RETURN_DELAY_TIME]); }
  bool imu_mode_changed() { bool c = mode_changed_; mode_changed_ = false; return c; }
  const uint8_t* table() const { return table_; }
  uint16_t packet_errors() const { return get_u16(ADDR_PACKET_ERROR_COUNT); }

 private:
  void handle_packet();
  void answer(uint8_t error, const uint8_t* data, uint16_t n);
  uint8_t write_items(uint16_t address, const uint8_t* data, uint16_t n);
  void count_error();
  uint16_t get_u16(uint16_t address) const { return (uint16_t)(table_[address] | (table_[address + 1] << 8)); }
  void put(uint16_t address, uint32_t value, uint8_t size);

  Sink& host_;
  Sink& bus_;
  uint8_t table_[LEGS_BOARD_TABLE_SIZE];
  uint8_t raw_[MAX_PACKET_BYTES];   // the packet as received (stuffed), forwarded as is
  uint8_t body_[MAX_PACKET_BYTES];  // instruction and parameters, unstuffed
  uint16_t raw_len_;
  uint16_t body_len_;
  uint16_t expected_;
  uint32_t last_byte_us_;
  bool mode_changed_;
};

}  // namespace legs
