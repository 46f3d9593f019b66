// jobs.cpp - see jobs.h.
#include "jobs.h"
#include "encoder.h"
#include "motor.h"

static job_t jobs_ring[PROTO_JOB_SLOTS];
static uint8_t jobs_head;        // next to run
static uint8_t jobs_count;       // queued, not counting the running one (which holds a slot too)
static bool jobs_running;
static job_t jobs_cur;
static uint32_t jobs_start;      // board ms the running job began
static enc_guard_t jobs_guard;   // a rotary job's end (encoder.h)

void jobs_init(void)
{
  jobs_head = 0;
  jobs_count = 0;
  jobs_running = false;
}

bool jobs_push(const job_t *job)
{
  // The running job keeps its slot until it ends: 20 entries means 20 jobs accepted, not 21.
  if (jobs_count + (jobs_running ? 1 : 0) >= PROTO_JOB_SLOTS) { return false; }
  uint8_t tail = (uint8_t)((jobs_head + jobs_count) % PROTO_JOB_SLOTS);
  jobs_ring[tail] = *job;
  jobs_count++;
  return true;
}

void jobs_flush(void) { jobs_count = 0; }

void jobs_clear(void)
{
  jobs_count = 0;
  jobs_running = false;
}

bool jobs_busy(void) { return jobs_running || jobs_count > 0; }
uint8_t jobs_queued(void) { return jobs_count; }

static void jobs_start_next(uint32_t now)
{
  jobs_cur = jobs_ring[jobs_head];
  jobs_head = (uint8_t)((jobs_head + 1) % PROTO_JOB_SLOTS);
  jobs_count--;
  uint8_t mask = jobs_cur.kind == JOB_PAUSE ? 0 : jobs_cur.mask;
  // Float the previous job's motors that this one does not use; keep the others turning.
  for (uint8_t m = 0; m < PROTO_MOTOR_COUNT; m++) {
    if (motor_mode(m) == MOTOR_JOB && !(mask & (1u << m))) { motor_float(m); }
  }
  for (uint8_t m = 0; m < PROTO_MOTOR_COUNT; m++) {
    if (mask & (1u << m)) { motor_set(m, jobs_cur.power[m], MOTOR_JOB, 0); }
  }
  enc_guard_start(&jobs_guard, jobs_cur.amount, now);
  jobs_start = now;
  jobs_running = true;
}

static bool jobs_done(uint32_t now)
{
  if (jobs_cur.kind != JOB_PAUSE && !motor_any(MOTOR_JOB)) { return true; }
  if (jobs_cur.kind == JOB_ROTARY) {
    return enc_guard_check(&jobs_guard, now) != ENC_GUARD_RUNNING;
  }
  return now - jobs_start >= jobs_cur.amount;
}

static void jobs_step(uint32_t now)
{
  if (jobs_running && jobs_done(now)) {
    if (jobs_count > 0) {
      jobs_start_next(now);
      return;
    }
    jobs_running = false;
    if (jobs_cur.kind == JOB_ROTARY && motor_any(MOTOR_JOB)) { motor_stop_all(); }
    for (uint8_t m = 0; m < PROTO_MOTOR_COUNT; m++) {
      if (motor_mode(m) == MOTOR_JOB) { motor_float(m); }
    }
    return;
  }
  if (!jobs_running && jobs_count > 0) { jobs_start_next(now); }
}

void jobs_tick(uint32_t now)
{
  jobs_step(now);
  motor_flush();        // a hand-over or an end goes to the motor board in this pass
}
