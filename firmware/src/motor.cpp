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
static uint32_t motor_rotary_goal;    // 4 * units: compared with enc_progress, a sum of four
static enc_mark_t motor_rotary_from;

void motor_init(void)
{
  for (uint8_t i = 0; i < PROTO_MOTOR_COUNT; i++) {
    motors[i].power = 0;
    motors[i].mode = MOTOR_IDLE;
    motors[i].deadline = 0;
  }
  motor_rotary_on = false;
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

void motor_rotary_start(uint32_t units)
{
  enc_mark(&motor_rotary_from);
  motor_rotary_goal = units * PROTO_DRIVE_MOTORS;
  motor_rotary_on = true;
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
    else if (enc_progress(&motor_rotary_from) >= motor_rotary_goal) { motor_stop_all(); }
  }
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
