// Protocol 2.0 device of the IMU board: packet parsing, the control table, status packets.
#include "dxl_device.h"

namespace legs {

namespace {

enum Access : uint8_t { R = 0, RW = 1 };
enum Memory : uint8_t { RAM = 0, EEPROM = 1 };

struct ItemDef {
  uint16_t address;
  uint8_t size;
  uint8_t access;
  uint32_t deflt;
};

#define LEGS_ITEM_DEF(ident, name, address, size, access, memory, deflt, sgn) \
  {address, size, access, (uint32_t)(deflt)},
const ItemDef ITEMS[] = {LEGS_BOARD_TABLE(LEGS_ITEM_DEF)};
#undef LEGS_ITEM_DEF
const size_t ITEM_COUNT = sizeof(ITEMS) / sizeof(ITEMS[0]);

const uint8_t HEADER[4] = {0xFF, 0xFF, 0xFD, 0x00};

uint16_t rd16(const uint8_t* p) { return (uint16_t)(p[0] | (p[1] << 8)); }

}  // namespace

uint16_t crc16(uint16_t crc, const uint8_t* data, size_t n) {
  // CRC-16/BUYPASS as DYNAMIXEL uses it: polynomial 0x8005, MSB first, initial value 0.
  for (size_t i = 0; i < n; ++i) {
    crc ^= (uint16_t)(data[i] << 8);
    for (int b = 0; b < 8; ++b) crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x8005) : (uint16_t)(crc << 1);
  }
  return crc;
}

BoardDevice::BoardDevice(Sink& host, Sink& bus)
    : host_(host), bus_(bus), raw_len_(0), body_len_(0), expected_(0), last_byte_us_(0), mode_changed_(false) {
  reset_table();
}

void BoardDevice::reset_table() {
  for (size_t i = 0; i < LEGS_BOARD_TABLE_SIZE; ++i) table_[i] = 0;
  for (size_t i = 0; i < ITEM_COUNT; ++i) put(ITEMS[i].address, ITEMS[i].deflt, ITEMS[i].size);
}

void BoardDevice::put(uint16_t address, uint32_t value, uint8_t size) {
  for (uint8_t k = 0; k < size; ++k) table_[address + k] = (uint8_t)(value >> (8 * k));
}

void BoardDevice::count_error() {
  uint16_t n = get_u16(ADDR_PACKET_ERROR_COUNT);
  if (n < 0xFFFF) put(ADDR_PACKET_ERROR_COUNT, n + 1, 2);
}

void BoardDevice::imu_sample(const int16_t gravity[3], const int16_t gyro[3], uint8_t calibration,
                             uint32_t time_us) {
  for (int k = 0; k < 3; ++k) {
    put(ADDR_GRAVITY_X + 2 * k, (uint16_t)gravity[k], 2);
    put(ADDR_GYRO_X + 2 * k, (uint16_t)gyro[k], 2);
  }
  put(ADDR_IMU_CALIBRATION_STATUS, calibration, 1);
  put(ADDR_SAMPLE_TIME, time_us, 4);
  uint32_t count = (uint32_t)table_[ADDR_SAMPLE_COUNTER] | ((uint32_t)table_[ADDR_SAMPLE_COUNTER + 1] << 8) |
                   ((uint32_t)table_[ADDR_SAMPLE_COUNTER + 2] << 16) | ((uint32_t)table_[ADDR_SAMPLE_COUNTER + 3] << 24);
  put(ADDR_SAMPLE_COUNTER, count + 1, 4);
}

void BoardDevice::set_imu_status(uint8_t status) { put(ADDR_IMU_STATUS, status, 1); }

void BoardDevice::feed(uint8_t byte, uint32_t now_us) {
  if (raw_len_ > 0 && (uint32_t)(now_us - last_byte_us_) > PACKET_GAP_US) {
    raw_len_ = 0;  // a stalled packet: start over
    count_error();
  }
  last_byte_us_ = now_us;
  if (raw_len_ < 4) {  // hunting for the header FF FF FD 00
    if (byte == HEADER[raw_len_]) {
      raw_[raw_len_++] = byte;
    } else if (byte != 0xFF) {
      raw_len_ = 0;
    } else if (raw_len_ != 2) {  // FF FF FF stays FF FF; anything else restarts at this FF
      raw_[0] = 0xFF;
      raw_len_ = 1;
    }
    return;
  }
  raw_[raw_len_++] = byte;
  if (raw_len_ == 7) {
    uint16_t length = rd16(&raw_[5]);
    if (length < 3 || (uint32_t)length + 7 > MAX_PACKET_BYTES) {
      count_error();
      raw_len_ = 0;
      return;
    }
    expected_ = (uint16_t)(length + 7);
  }
  if (raw_len_ >= 7 && raw_len_ == expected_) {
    uint16_t crc = crc16(0, raw_, raw_len_ - 2);
    if (crc == rd16(&raw_[raw_len_ - 2])) {
      // unstuff instruction + parameters: FF FF FD FD -> FF FF FD
      body_len_ = 0;
      for (uint16_t i = 7; i < raw_len_ - 2; ++i) {
        if (i >= 10 && raw_[i] == 0xFD && raw_[i - 1] == 0xFD && raw_[i - 2] == 0xFF && raw_[i - 3] == 0xFF) continue;
        body_[body_len_++] = raw_[i];
      }
      handle_packet();
    } else {
      count_error();
    }
    raw_len_ = 0;
  }
}

void BoardDevice::answer(uint8_t error, const uint8_t* data, uint16_t n) {
  // status packet: header, id, length, 0x55, error, data (stuffed), CRC
  static uint8_t out[MAX_PACKET_BYTES];
  uint16_t len = 0;
  for (int k = 0; k < 4; ++k) out[len++] = HEADER[k];
  out[len++] = id();
  len += 2;  // length, filled in below
  out[len++] = INST_STATUS;
  out[len++] = error;
  for (uint16_t i = 0; i < n && len < MAX_PACKET_BYTES - 3; ++i) {
    out[len++] = data[i];
    if (data[i] == 0xFD && len >= 3 && out[len - 2] == 0xFF && out[len - 3] == 0xFF) out[len++] = 0xFD;
  }
  uint16_t length = (uint16_t)(len - 7 + 2);
  out[5] = (uint8_t)length;
  out[6] = (uint8_t)(length >> 8);
  uint16_t crc = crc16(0, out, len);
  out[len++] = (uint8_t)crc;
  out[len++] = (uint8_t)(crc >> 8);
  host_.write(out, len);
}

uint8_t BoardDevice::write_items(uint16_t address, const uint8_t* data, uint16_t n) {
  if ((uint32_t)address + n > LEGS_BOARD_TABLE_SIZE || n == 0) return ERR_ACCESS;
  for (size_t i = 0; i < ITEM_COUNT; ++i) {  // every touched item must be writable
    const ItemDef& it = ITEMS[i];
    if (it.address < address + n && it.address + it.size > address && it.access != RW) return ERR_ACCESS;
  }
  for (uint16_t a = address; a < address + n; ++a) {  // and every written byte must belong to an item
    bool inside = false;
    for (size_t i = 0; i < ITEM_COUNT && !inside; ++i) inside = ITEMS[i].address <= a && a < ITEMS[i].address + ITEMS[i].size;
    if (!inside) return ERR_ACCESS;
  }
  if (address <= ADDR_IMU_MODE && ADDR_IMU_MODE < address + n) {
    uint8_t mode = data[ADDR_IMU_MODE - address];
    if (mode != 0x08 && mode != 0x0C) return ERR_DATA_RANGE;  // BNO055 IMU or NDOF fusion
  }
  if (address <= ADDR_ID && ADDR_ID < address + n && data[ADDR_ID - address] > 252) return ERR_DATA_RANGE;
  if (address <= ADDR_BAUD_RATE && ADDR_BAUD_RATE < address + n && data[ADDR_BAUD_RATE - address] > 6) return ERR_DATA_RANGE;
  uint8_t old_mode = table_[ADDR_IMU_MODE];
  for (uint16_t i = 0; i < n; ++i) table_[address + i] = data[i];
  if (table_[ADDR_IMU_MODE] != old_mode) mode_changed_ = true;
  return ERR_NONE;
}

void BoardDevice::handle_packet() {
  const uint8_t target = raw_[4];
  const uint8_t inst = body_[0];
  const uint8_t* p = body_ + 1;
  const uint16_t np = (uint16_t)(body_len_ - 1);
  const uint8_t me = id();
  if (inst == INST_STATUS) return;  // a status packet on the host link: not ours to answer

  if (inst == INST_SYNC_WRITE && np >= 4) {  // apply our slice, and forward it all to the servos
    uint16_t address = rd16(p), len = rd16(p + 2);
    for (uint16_t i = 4; len > 0 && i + 1 + len <= np; i = (uint16_t)(i + 1 + len)) {
      if (p[i] == me) write_items(address, p + i + 1, len);
    }
    bus_.write(raw_, raw_len_);
    return;
  }
  if (target == BROADCAST_ID && inst == INST_PING) {
    uint8_t info[3] = {(uint8_t)(LEGS_BOARD_MODEL_NUMBER & 0xFF), (uint8_t)(LEGS_BOARD_MODEL_NUMBER >> 8),
                       table_[ADDR_FIRMWARE_VERSION]};
    answer(ERR_NONE, info, 3);
    bus_.write(raw_, raw_len_);
    return;
  }
  if (target != me) {  // the servos' business (including broadcast and group reads)
    bus_.write(raw_, raw_len_);
    return;
  }
  switch (inst) {
    case INST_PING: {
      uint8_t info[3] = {table_[ADDR_MODEL_NUMBER], table_[ADDR_MODEL_NUMBER + 1], table_[ADDR_FIRMWARE_VERSION]};
      answer(ERR_NONE, info, 3);
      break;
    }
    case INST_READ: {
      if (np != 4) { answer(ERR_DATA_LENGTH, 0, 0); break; }
      uint16_t address = rd16(p), len = rd16(p + 2);
      if ((uint32_t)address + len > LEGS_BOARD_TABLE_SIZE) { answer(ERR_ACCESS, 0, 0); break; }
      answer(ERR_NONE, table_ + address, len);
      break;
    }
    case INST_WRITE: {
      if (np < 3) { answer(ERR_DATA_LENGTH, 0, 0); break; }
      uint8_t reply_id = me;  // a write of the ID answers from the old ID
      uint8_t error = write_items(rd16(p), p + 2, (uint16_t)(np - 2));
      if (error == ERR_NONE && reply_id != id()) {
        uint8_t new_id = id();
        table_[ADDR_ID] = reply_id;
        answer(ERR_NONE, 0, 0);
        table_[ADDR_ID] = new_id;
      } else {
        answer(error, 0, 0);
      }
      break;
    }
    default:
      answer(ERR_INSTRUCTION, 0, 0);
  }
}

}  // namespace legs
