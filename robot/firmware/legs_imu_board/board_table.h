// The IMU board's control table: the one robot/control_table.py defines (BOARD) and the virtual
// robot serves. tests/test_robot_firmware.py parses the LEGS_BOARD_TABLE list below and compares it,
// item by item, with the Python table: change both together.
//
// X(identifier, name, address, size, access R|RW, memory RAM|EEPROM, default, signed)
// Little-endian on the bus; signed items are two's complement. Units: gravity 0.01 m/s^2 (the
// BNO055's gravity vector, +9.81 along the axis pointing up), gyro 1/900 rad/s, sample time us.
#pragma once

#define LEGS_BOARD_TABLE_SIZE 128
#define LEGS_BOARD_MODEL_NUMBER 0x4C47
#define LEGS_BOARD_FIRMWARE_VERSION 1
#define LEGS_BOARD_DEFAULT_ID 200

// LEGS_BOARD_TABLE begin
#define LEGS_BOARD_TABLE(X) \
  X(MODEL_NUMBER, "Model Number", 0, 2, R, EEPROM, 0x4C47, 0) \
  X(MODEL_INFORMATION, "Model Information", 2, 4, R, EEPROM, 0, 0) \
  X(FIRMWARE_VERSION, "Firmware Version", 6, 1, R, EEPROM, 1, 0) \
  X(ID, "ID", 7, 1, RW, EEPROM, 200, 0) \
  X(BAUD_RATE, "Baud Rate", 8, 1, RW, EEPROM, 3, 0) \
  X(RETURN_DELAY_TIME, "Return Delay Time", 9, 1, RW, EEPROM, 0, 0) \
  X(IMU_MODE, "IMU Mode", 10, 1, RW, RAM, 8, 0) \
  X(IMU_CALIBRATION_STATUS, "IMU Calibration Status", 11, 1, R, RAM, 0, 0) \
  X(IMU_STATUS, "IMU Status", 12, 1, R, RAM, 0, 0) \
  X(TABLE_VERSION, "Table Version", 13, 1, R, RAM, 1, 0) \
  X(PACKET_ERROR_COUNT, "Packet Error Count", 14, 2, R, RAM, 0, 0) \
  X(SAMPLE_COUNTER, "Sample Counter", 16, 4, R, RAM, 0, 0) \
  X(GRAVITY_X, "Gravity X", 20, 2, R, RAM, 0, 1) \
  X(GRAVITY_Y, "Gravity Y", 22, 2, R, RAM, 0, 1) \
  X(GRAVITY_Z, "Gravity Z", 24, 2, R, RAM, 0, 1) \
  X(GYRO_X, "Gyro X", 26, 2, R, RAM, 0, 1) \
  X(GYRO_Y, "Gyro Y", 28, 2, R, RAM, 0, 1) \
  X(GYRO_Z, "Gyro Z", 30, 2, R, RAM, 0, 1) \
  X(SAMPLE_TIME, "Sample Time", 32, 4, R, RAM, 0, 0) \
  X(GROUND_TRUTH_VALID, "Ground Truth Valid", 64, 1, R, RAM, 0, 0) \
  X(GROUND_TRUTH_TIME, "Ground Truth Time", 68, 4, R, RAM, 0, 0) \
  X(GROUND_TRUTH_POSITION_X, "Ground Truth Position X", 72, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_POSITION_Y, "Ground Truth Position Y", 76, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_POSITION_Z, "Ground Truth Position Z", 80, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_QUATERNION_W, "Ground Truth Quaternion W", 84, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_QUATERNION_X, "Ground Truth Quaternion X", 88, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_QUATERNION_Y, "Ground Truth Quaternion Y", 92, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_QUATERNION_Z, "Ground Truth Quaternion Z", 96, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_VELOCITY_X, "Ground Truth Velocity X", 100, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_VELOCITY_Y, "Ground Truth Velocity Y", 104, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_VELOCITY_Z, "Ground Truth Velocity Z", 108, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_ANGULAR_VELOCITY_X, "Ground Truth Angular Velocity X", 112, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_ANGULAR_VELOCITY_Y, "Ground Truth Angular Velocity Y", 116, 4, R, RAM, 0, 1) \
  X(GROUND_TRUTH_ANGULAR_VELOCITY_Z, "Ground Truth Angular Velocity Z", 120, 4, R, RAM, 0, 1)
// LEGS_BOARD_TABLE end
