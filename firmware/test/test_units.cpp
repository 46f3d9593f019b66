// test_units.cpp - motor board encoding, encoder poller, motor scheduler, job runner, watchdog.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "bus.h"
#include "encoder.h"
#include "fake_hal.h"
#include "jobs.h"
#include "mboard.h"
#include "motor.h"
#include "wdog.h"

using Events = std::vector<std::string>;

TEST(MotorBoard, RunBytes)
{
  mboard_set_original(false);                   // CRC mode's bytes
  uint8_t b[2];
  ASSERT_EQ(mboard_encode_run(0, 100, b), 2);
  EXPECT_EQ(b[0], 0 << 5 | 24 | 2 << 1);
  EXPECT_EQ(b[1], 255);
  ASSERT_EQ(mboard_encode_run(3, -50, b), 2);
  EXPECT_EQ(b[0], 3 << 5 | 24 | 3 << 1);
  EXPECT_EQ(b[1], 128);                         // round(127.5)
  ASSERT_EQ(mboard_encode_run(5, 1, b), 2);
  EXPECT_EQ(b[0], 5 << 5 | 24 | 2 << 1);
  EXPECT_EQ(b[1], 3);                           // round(2.55)
  ASSERT_EQ(mboard_encode_run(2, 0, b), 1);
  EXPECT_EQ(b[0], 2 << 5 | 16);                 // power 0 is a float
}

TEST(MotorBoard, OriginalFormatWritesTheOriginalBytes)
{
  // The original firmware (SDPArduino) wrote Wire.write(int(power * 2.55)) with the Uno's
  // 32-bit double, and ran a motor at 0 rather than floating it. Every power, both signs.
  mboard_set_original(true);
  for (int p = -100; p <= 100; p++) {
    uint8_t b[2];
    ASSERT_EQ(mboard_encode_run(1, (int8_t)p, b), 2) << p;
    volatile float scale = 2.55f;                // the AVR's double is this float
    int mag = p < 0 ? -p : p;
    EXPECT_EQ(b[1], (uint8_t)(int)((float)mag * scale)) << p;
    EXPECT_EQ(b[0], 1 << 5 | 24 | (p < 0 ? 3 : 2) << 1) << p;
  }
  uint8_t b[2];
  mboard_encode_run(0, 50, b);
  EXPECT_EQ(b[1], 127);                         // int(127.5): one below CRC mode's 128
  mboard_set_original(false);
  mboard_encode_run(0, 50, b);
  EXPECT_EQ(b[1], 128);
}

TEST(MotorBoard, EveryPowerRoundTripsThroughTheDecoder)
{
  fake::reset();
  mboard_set_original(false);
  for (int p = -100; p <= 100; p++) {
    mboard_run(1, (int8_t)p);
    Events e = fake::take_events();
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0], p == 0 ? std::string("float 1") : "motor 1 " + std::to_string(p));
  }
  mboard_stop_all();
  mboard_float(4);
  EXPECT_EQ(fake::take_events(), (Events{"stopall", "float 4"}));
}

TEST(MotorBoard, QueueWritesInOrderOnlyWhenFlushed)
{
  fake::reset();
  mboard_queue_init();
  mboard_queue_stop_all();                      // a stop-all, then runs, in one line (R 0)
  mboard_queue_run(0, 50);
  mboard_queue_run(0, -20);                     // the same motor twice: both go, in order
  mboard_queue_float(3);
  mboard_queue_run(2, 0);
  EXPECT_EQ(mboard_pending(), 5u);
  EXPECT_TRUE(fake::take_events().empty());
  EXPECT_TRUE(mboard_flush());
  EXPECT_EQ(mboard_pending(), 0u);
  EXPECT_EQ(fake::take_events(),
            (Events{"stopall", "motor 0 50", "motor 0 -20", "float 3", "float 2"}));
  EXPECT_TRUE(mboard_flush());                  // nothing left: nothing written
  EXPECT_EQ(fake::i2c_writes(), 5u);
}

TEST(MotorBoard, FullQueueIsWrittenOutFirstSoOrderHolds)
{
  fake::reset();
  mboard_queue_init();
  Events want;
  for (int i = 0; i < 3 * MBOARD_QUEUE_LEN + 1; i++) {
    mboard_queue_run((uint8_t)(i % 6), (int8_t)(i + 1));
    want.push_back("motor " + std::to_string(i % 6) + " " + std::to_string(i + 1));
  }
  EXPECT_LE(mboard_pending(), (unsigned)MBOARD_QUEUE_LEN);
  mboard_flush();
  EXPECT_EQ(fake::take_events(), want);
}

TEST(MotorBoard, FlushReportsASilentBoardButSendsEveryOrder)
{
  fake::reset();
  mboard_queue_init();
  fake::set_nack(PROTO_I2C_MOTOR_BOARD, true);
  mboard_queue_run(0, 10);
  mboard_queue_run(1, 10);
  EXPECT_FALSE(mboard_flush());
  EXPECT_EQ(fake::i2c_writes(), 2u);
  EXPECT_EQ(mboard_pending(), 0u);
}

TEST(Encoder, PollsEveryFiveMs)
{
  fake::reset();
  enc_init(0);
  for (uint32_t t = 0; t < 100; t++) { enc_poll(t); }
  EXPECT_EQ(fake::boards().enc_reads, 20u);
  // A stall (blocked bus) does not cause a burst of catch-up reads.
  enc_poll(1000);
  enc_poll(1001);
  enc_poll(1004);
  EXPECT_EQ(fake::boards().enc_reads, 21u);
  enc_poll(1005);
  EXPECT_EQ(fake::boards().enc_reads, 22u);
}

TEST(Encoder, AccumulatesSignedAndMeasuresFromMarks)
{
  fake::reset();
  enc_init(0);
  enc_mark_t a;
  enc_mark(&a);
  fake::boards().enc_pending[0] = 300;     // more than one read can carry
  fake::boards().enc_pending[1] = -40;
  fake::boards().enc_pending[4] = 1000;    // the grabber's channel is not a drive motor
  enc_poll(0);
  EXPECT_EQ(enc_total(0), 127);
  EXPECT_EQ(enc_progress(&a), 167u);
  enc_mark_t b;
  enc_mark(&b);
  enc_poll(5);
  enc_poll(10);
  EXPECT_EQ(enc_total(0), 300);
  EXPECT_EQ(enc_total(1), -40);
  EXPECT_EQ(enc_progress(&a), 340u);
  EXPECT_EQ(enc_progress(&b), 173u);
}

TEST(Encoder, ShortReadsAreCountedNotAdded)
{
  fake::reset();
  enc_init(0);
  fake::set_nack(PROTO_I2C_ENCODER_BOARD, true);
  fake::boards().enc_pending[0] = 10;
  enc_poll(0);
  EXPECT_EQ(enc_errors(), 1u);
  EXPECT_EQ(enc_total(0), 0);
}

class Sched : public ::testing::Test {
 protected:
  void SetUp() override
  {
    fake::reset();
    bus_init();
    motor_init();
    enc_init(0);
    jobs_init();
    wdog_init(0);
  }
  void tick(uint32_t t)
  {
    enc_poll(t);
    motor_tick(t);
    jobs_tick(t);
    wdog_tick(t);
  }
};

TEST_F(Sched, TimedStopsEachMotorAtItsDeadline)
{
  motor_set(0, 50, MOTOR_TIMED, 100);
  motor_set(1, 50, MOTOR_TIMED, 200);
  EXPECT_EQ(motor_mode(1), MOTOR_TIMED);        // the state changes at once, the write waits
  EXPECT_TRUE(fake::take_events().empty());
  motor_flush();
  EXPECT_EQ(fake::take_events(), (Events{"motor 0 50", "motor 1 50"}));
  tick(99);
  EXPECT_TRUE(fake::take_events().empty());
  tick(100);
  EXPECT_EQ(fake::take_events(), (Events{"float 0"}));
  EXPECT_EQ(motor_mode(1), MOTOR_TIMED);
  tick(200);
  EXPECT_EQ(fake::take_events(), (Events{"float 1"}));
  EXPECT_TRUE(motor_all_idle());
}

TEST_F(Sched, TimedDeadlineAcrossTheClockWrap)
{
  uint32_t t0 = 0xFFFFFF00u;
  motor_set(2, 10, MOTOR_TIMED, t0 + 0x200);     // wraps past zero
  fake::take_events();
  motor_tick(t0 + 0x100);
  EXPECT_EQ(motor_mode(2), MOTOR_TIMED);
  motor_tick(t0 + 0x200);
  EXPECT_EQ(motor_mode(2), MOTOR_IDLE);
}

TEST_F(Sched, RotaryUsesTheMeanOfAbsoluteCounts)
{
  for (uint8_t m = 0; m < 4; m++) { motor_set(m, (int8_t)(m % 2 ? -60 : 60), MOTOR_ROTARY, 0); }
  motor_rotary_start(50, 0);
  motor_flush();
  fake::take_events();
  fake::boards().enc_pending[0] = 100;        // one wheel alone: mean 25
  fake::boards().enc_pending[1] = -99;        // mean 49.75
  tick(5);
  EXPECT_TRUE(fake::take_events().empty());
  fake::boards().enc_pending[2] = 1;          // mean 50
  tick(10);
  EXPECT_EQ(fake::take_events(), (Events{"stopall"}));
  EXPECT_TRUE(motor_all_idle());
}

TEST_F(Sched, RotaryCancelledWhenItsMotorsAreTakenOver)
{
  motor_set(0, 60, MOTOR_ROTARY, 0);
  motor_rotary_start(10, 0);
  motor_set(0, 30, MOTOR_FOREVER, 0);
  tick(5);
  fake::boards().enc_pending[0] = 100;
  tick(10);
  fake::take_events();
  tick(15);
  EXPECT_TRUE(fake::take_events().empty());   // no stop-all from an R that no longer runs
  EXPECT_EQ(motor_mode(0), MOTOR_FOREVER);
}

TEST_F(Sched, WatchdogStopsEveryMotion)
{
  // A timed motor, a V motor, a job: each is stopped when nothing fed the watchdog for its time.
  const uint8_t modes[3] = {MOTOR_TIMED, MOTOR_FOREVER, MOTOR_ROTARY};
  uint32_t t = 0;
  for (uint8_t k = 0; k < 3; k++) {
    motor_set(k, 60, modes[k], t + 100000);
    motor_flush();
    fake::take_events();
    wdog_feed(t);
    tick(t + PROTO_WDOG_DEFAULT_MS - 1);
    EXPECT_EQ(motor_mode(k), modes[k]) << (int)k;
    tick(t + PROTO_WDOG_DEFAULT_MS);
    EXPECT_EQ(fake::take_events(), (Events{"stopall"})) << (int)k;
    EXPECT_TRUE(motor_all_idle());
    EXPECT_EQ(wdog_trips(), k + 1u);
    t += 2 * PROTO_WDOG_DEFAULT_MS;
  }
  job_t j = {JOB_TIMED, 1u << 3, 60000, {0, 0, 0, 40, 0, 0}};
  ASSERT_TRUE(jobs_push(&j));
  wdog_feed(t);
  tick(t);
  tick(t + PROTO_WDOG_DEFAULT_MS);
  EXPECT_FALSE(jobs_busy());
  EXPECT_TRUE(motor_all_idle());
  tick(t + 10 * PROTO_WDOG_DEFAULT_MS);         // nothing runs: nothing to stop, no trip
  EXPECT_EQ(wdog_trips(), 4u);
}

TEST_F(Sched, RotaryEndsWhenItStallsOrOutlastsItsBound)
{
  wdog_set(60000);                             // the watchdog is not what this is about
  // stall: no progress for PROTO_ROTARY_STALL_MS
  motor_set(0, 50, MOTOR_ROTARY, 0);
  motor_rotary_start(100, 0);
  motor_flush();
  fake::take_events();
  tick(PROTO_ROTARY_STALL_MS - 1);
  EXPECT_EQ(motor_mode(0), MOTOR_ROTARY);
  tick(PROTO_ROTARY_STALL_MS);
  EXPECT_EQ(fake::take_events(), (Events{"stopall"}));
  // the time bound: creeping one count at a time, never stalled, never there
  uint32_t t0 = 1000;
  motor_set(0, 50, MOTOR_ROTARY, 0);
  motor_rotary_start(100, t0);
  motor_flush();
  fake::take_events();
  uint32_t bound = PROTO_ROTARY_BOUND_BASE_MS + 100 * PROTO_ROTARY_BOUND_MS_PER_UNIT;
  uint32_t t = t0;
  for (; t < t0 + bound; t++) {
    if ((t - t0) % 100 == 0) { fake::boards().enc_pending[0] += 1; }
    tick(t);
    ASSERT_EQ(motor_mode(0), MOTOR_ROTARY) << t - t0;
  }
  tick(t);
  EXPECT_EQ(fake::take_events(), (Events{"stopall"}));
  EXPECT_EQ(enc_guard_trips(), 2u);
}

TEST_F(Sched, WatchdogDefaultsFollowTheFormat)
{
  EXPECT_EQ(wdog_timeout(), PROTO_WDOG_DEFAULT_MS);
  wdog_set_default(true);
  EXPECT_EQ(wdog_timeout(), PROTO_WDOG_CRC_DEFAULT_MS);
  wdog_set(800);
  EXPECT_EQ(wdog_timeout(), 800u);
  wdog_set_default(false);
  EXPECT_EQ(wdog_timeout(), PROTO_WDOG_DEFAULT_MS);
}

TEST_F(Sched, WatchdogTimeoutIsSettableAndDropsJobs)
{
  wdog_set(50);
  EXPECT_EQ(wdog_timeout(), 50u);
  job_t j = {JOB_TIMED, 1u << 3, 60000, {0, 0, 0, 40, 0, 0}};
  ASSERT_TRUE(jobs_push(&j));
  ASSERT_TRUE(jobs_push(&j));
  tick(1);
  motor_set(0, 10, MOTOR_FOREVER, 0);
  wdog_feed(1);
  tick(50);
  EXPECT_TRUE(jobs_busy());
  tick(51);
  EXPECT_FALSE(jobs_busy());
}

TEST_F(Sched, JobRingHoldsTwentyTheRunningOneIncluded)
{
  job_t j = {JOB_TIMED, 1, 100, {10, 0, 0, 0, 0, 0}};
  for (int i = 0; i < PROTO_JOB_SLOTS; i++) { ASSERT_TRUE(jobs_push(&j)) << i; }
  EXPECT_FALSE(jobs_push(&j));
  tick(0);                                     // the first starts and still holds its slot
  EXPECT_EQ(jobs_queued(), PROTO_JOB_SLOTS - 1);
  EXPECT_FALSE(jobs_push(&j));
  tick(100);                                   // the first is done: its slot is free
  EXPECT_TRUE(jobs_push(&j));
  EXPECT_FALSE(jobs_push(&j));
  // Run the ring round several times: each 100 ms job hands over to the next.
  for (uint32_t t = 1; t <= 100 * 22; t++) { tick(t); }
  EXPECT_FALSE(jobs_busy());
  EXPECT_EQ(motor_mode(0), MOTOR_IDLE);
}

TEST_F(Sched, EachSchedulerWritesBeforeItReturns)
{
  motor_set(0, 50, MOTOR_TIMED, 10);
  motor_set(1, 50, MOTOR_FOREVER, 0);
  motor_flush();
  fake::take_events();
  motor_tick(10);
  EXPECT_EQ(fake::take_events(), (Events{"float 0"}));
  EXPECT_TRUE(wdog_tick(PROTO_WDOG_DEFAULT_MS));
  EXPECT_EQ(fake::take_events(), (Events{"stopall"}));
  job_t j = {JOB_TIMED, 0x04, 50, {0, 0, 30, 0, 0, 0}};
  ASSERT_TRUE(jobs_push(&j));
  jobs_tick(600);
  EXPECT_EQ(fake::take_events(), (Events{"motor 2 30"}));
  jobs_tick(650);
  EXPECT_EQ(fake::take_events(), (Events{"float 2"}));
  EXPECT_EQ(mboard_pending(), 0u);
}

TEST_F(Sched, JobHandoverKeepsSharedMotorsRunning)
{
  job_t a = {JOB_TIMED, 0x03, 100, {50, 50, 0, 0, 0, 0}};
  job_t b = {JOB_TIMED, 0x06, 100, {0, -50, 20, 0, 0, 0}};
  jobs_push(&a);
  jobs_push(&b);
  tick(0);
  EXPECT_EQ(fake::take_events(), (Events{"motor 0 50", "motor 1 50"}));
  tick(100);
  EXPECT_EQ(fake::take_events(), (Events{"float 0", "motor 1 -50", "motor 2 20"}));
  tick(200);
  EXPECT_EQ(fake::take_events(), (Events{"float 1", "float 2"}));
}

TEST_F(Sched, FlushKeepsTheRunningJob)
{
  job_t a = {JOB_TIMED, 0x01, 100, {50, 0, 0, 0, 0, 0}};
  jobs_push(&a);
  jobs_push(&a);
  tick(0);
  jobs_flush();
  EXPECT_TRUE(jobs_busy());
  EXPECT_EQ(jobs_queued(), 0u);
  tick(100);
  EXPECT_FALSE(jobs_busy());
}
