// jobs.h - the Venus 1.0 motor-job buffer: PROTO_JOB_SLOTS jobs (the running one included) run
// one after another.
//
// Venus 1.0 queued its grid moves on the board so the robot kept moving while the PC was late.
// A job is   J seq chk kind amount (motor power)+   kind 0: run for amount ms,
//                                                   kind 1: until the encoder mean reaches amount
//       or   P seq chk ms                           a pause: the previous job's motors float
// and F drops the queued jobs (the running one finishes); S drops everything.
// A finished job hands over to the next one without stopping the motors the next one uses
// (continuous motion is the point); the motors it does not use are floated. The last job of a
// run stops as its direct twin would: a timed job floats its motors, a rotary job stops all.
// Direct M/R/V commands may take motors away from a job at any time; a job whose motors were
// all taken away is finished (a rotary job would otherwise wait for counts that never come).
#ifndef JOBS_H
#define JOBS_H

#include <stdint.h>
#include "proto_codes.h"

enum job_kind_t { JOB_TIMED = 0, JOB_ROTARY = 1, JOB_PAUSE = 2 };

struct job_t {
  uint8_t kind;                        // job_kind_t
  uint8_t mask;                        // bit m: motor m is in the job
  uint16_t amount;                     // ms or encoder units (<= 60000)
  int8_t power[PROTO_MOTOR_COUNT];     // power of motor m when its bit is set
};

void jobs_init(void);
bool jobs_push(const job_t *job);      // false when all PROTO_JOB_SLOTS are taken (running included)
void jobs_flush(void);                 // drop the queued jobs; the running one goes on
void jobs_clear(void);                 // drop all, running one too (after motor_stop_all)
void jobs_tick(uint32_t now);          // writes its motor orders before it returns
bool jobs_busy(void);                  // a job runs or waits
uint8_t jobs_queued(void);

#endif
