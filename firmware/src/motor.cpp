// motor.cpp - see motor.h.
#include "motor.h"
#include "encoder.h"
#include "mboard.h"

struct motor_t {
  int8_t power;
  uint8_t mode;
  uint32_t deadline;   // TIMED only, board ms
};

static motor_t motors[PROTO_MOTOR_COUNT];
static bool motor_rotary_on;
static enc_guard_t motor_rotary;
static uint32_t motor_resync_at;      // board ms of the next try to send the whole state again

void motor_init(void)
{
  for (uint8_t i = 0; i < PROTO_MOTOR_COUNT; i++) {
    motors[i].power = 0;
    motors[i].mode = MOTOR_IDLE;
    motors[i].deadline = 0;
  }
  motor_rotary_on = false;
  motor_resync_at = 0;
  mboard_queue_init();
}

void motor_set(uint8_t motor, int8_t power, uint8_t mode, uint32_t deadline)
{
  if (motor >= PROTO_MOTOR_COUNT) { return; }
  mboard_queue_run(motor, power);      // power 0 goes out as a float
  motors[motor].power = power;
  motors[motor].mode = power == 0 ? (uint8_t)MOTOR_IDLE : mode;
  motors[motor].deadline = deadline;
}

void motor_float(uint8_t motor)
{
  if (motor >= PROTO_MOTOR_COUNT) { return; }
  mboard_queue_float(motor);
  motors[motor].power = 0;
  motors[motor].mode = MOTOR_IDLE;
}

void motor_stop_all(void)
{
  mboard_queue_stop_all();
  for (uint8_t i = 0; i < PROTO_MOTOR_COUNT; i++) {
    motors[i].power = 0;
    motors[i].mode = MOTOR_IDLE;
  }
  motor_rotary_on = false;
}

void motor_rotary_start(uint32_t units, uint32_t now)
{
  enc_guard_start(&motor_rotary, units, now);
  motor_rotary_on = true;
}

// A motor-board write failed (bus stuck, board not answering): the board may not do what the
// scheduler believes. Send the whole state again, at most every PROTO_BUS_RETRY_MS, until a
// complete send goes through: a stop-all when nothing runs, else each motor's run or float.
static void motor_resync(uint32_t now)
{
  if (!mboard_out_of_sync() || mboard_pending() || (int32_t)(now - motor_resync_at) < 0) { return; }
  motor_resync_at = now + PROTO_BUS_RETRY_MS;
  mboard_sent();
  if (motor_all_idle()) {
    mboard_queue_stop_all();
    return;
  }
  for (uint8_t i = 0; i < PROTO_MOTOR_COUNT; i++) {
    if (motors[i].mode == MOTOR_IDLE) { mboard_queue_float(i); }
    else { mboard_queue_run(i, motors[i].power); }
  }
}

void motor_tick(uint32_t now)
{
  for (uint8_t i = 0; i < PROTO_MOTOR_COUNT; i++) {
    if (motors[i].mode == MOTOR_TIMED && (int32_t)(now - motors[i].deadline) >= 0) {
      motor_float(i);
    }
  }
  if (motor_rotary_on) {
    // Every R motor was taken over by a later command: nothing is left to stop.
    if (!motor_any(MOTOR_ROTARY)) { motor_rotary_on = false; }
    else if (enc_guard_check(&motor_rotary, now) != ENC_GUARD_RUNNING) { motor_stop_all(); }
  }
  mboard_flush();
  motor_resync(now);
  mboard_flush();
}

void motor_flush(void) { mboard_flush(); }

uint8_t motor_mode(uint8_t motor) { return motor < PROTO_MOTOR_COUNT ? motors[motor].mode : (uint8_t)MOTOR_IDLE; }
int8_t motor_power(uint8_t motor) { return motor < PROTO_MOTOR_COUNT ? motors[motor].power : 0; }

bool motor_any(uint8_t mode)
{
  for (uint8_t i = 0; i < PROTO_MOTOR_COUNT; i++) {
    if (motors[i].mode == mode) { return true; }
  }
  return false;
}

bool motor_all_idle(void) { return !motor_any(MOTOR_TIMED) && !motor_any(MOTOR_ROTARY)
                                   && !motor_any(MOTOR_FOREVER) && !motor_any(MOTOR_JOB); }
