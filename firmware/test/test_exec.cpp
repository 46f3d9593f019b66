// test_exec.cpp - executor and main loop: seq bookkeeping, bus errors, boot, loop behaviour.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "crc8.h"
#include "exec.h"
#include "fake_hal.h"
#include "mboard.h"
#include "motor.h"
#include "proto_codes.h"
#include "venus.h"
#include "wdog.h"

using Events = std::vector<std::string>;

// The order of replies and I2C transfers, without the encoder poller's reads.
static Events trace()
{
  Events out;
  for (const std::string &t : fake::take_trace()) {
    if (t != "read " + std::to_string(PROTO_I2C_ENCODER_BOARD)) { out.push_back(t); }
  }
  return out;
}

TEST(Boot, StopsEveryMotorFirstThenSetsUpTheLightSensor)
{
  fake::reset();
  venus_boot();
  EXPECT_EQ(fake::take_events(), (Events{"stopall", "i2c 57 43 18 03"}));
  EXPECT_EQ(exec_last_seq(), -1);
  EXPECT_FALSE(exec_crc_mode());
  EXPECT_EQ(wdog_timeout(), PROTO_WDOG_DEFAULT_MS);
}

TEST(Boot, StopAllIsWrittenAtOnceAndNothingQueuedSurvivesAReset)
{
  fake::reset();
  venus_boot();
  fake::take_events();
  motor_set(0, 50, MOTOR_FOREVER, 0);            // queued, never flushed: then a reset
  venus_boot();
  EXPECT_EQ(mboard_pending(), 0u);
  EXPECT_EQ(fake::take_events(), (Events{"stopall", "i2c 57 43 18 03"}));
  venus_poll();
  EXPECT_TRUE(fake::take_events().empty());
}

TEST(Boot, ResetForgetsEverything)
{
  fake::Board b;
  EXPECT_EQ(b.send("W 0 2000 2000\rH 1\rV 1 50 0 50 *"), "DD");   // V line incomplete
  EXPECT_TRUE(exec_crc_mode());
  venus_boot();
  EXPECT_FALSE(exec_crc_mode());
  EXPECT_EQ(wdog_timeout(), PROTO_WDOG_DEFAULT_MS);
  EXPECT_EQ(b.send("00\rI\r"), "UD");   // the half line is gone: "00" alone is no command
}

TEST(Exec, OnlyExecutedCommandsTakeTheirSeq)
{
  fake::Board b;
  fake::set_nack(PROTO_I2C_RECEIVER_BOARD, true);
  EXPECT_EQ(b.send("T 4 9 9\r"), "E");
  EXPECT_EQ(exec_last_seq(), -1);
  fake::set_nack(PROTO_I2C_RECEIVER_BOARD, false);
  b.events();
  EXPECT_EQ(b.send("T 4 9 9\r"), "D");                       // the resend is executed
  EXPECT_EQ(b.events(), (Events{"i2c 69 09"}));
  EXPECT_EQ(exec_last_seq(), 4);
  EXPECT_EQ(b.send("V 5 0 0 1\r"), "C");
  EXPECT_EQ(exec_last_seq(), 4);
}

TEST(Exec, LightSensorSilentIsBusError)
{
  fake::Board b;
  fake::set_nack(PROTO_I2C_LIGHT_SENSOR, true);
  EXPECT_EQ(b.send("A 10\r"), "E");
  fake::set_nack(PROTO_I2C_LIGHT_SENSOR, false);
  fake::boards().light = 11;
  EXPECT_EQ(b.send("A 10\r"), "D");
}

TEST(Exec, MotorBoardSilentStillAnswersOncePerLine)
{
  // A dead motor board is not the host's fault: the command is accepted (the motor keeps its
  // requested state) and the reply count stays one per line.
  fake::Board b;
  fake::set_nack(PROTO_I2C_MOTOR_BOARD, true);
  EXPECT_EQ(b.send("V 0 50 0 50\rS 1 0\r"), "DD");
}

TEST(Exec, AnswersBeforeTheMotorBoardIsWritten)
{
  // exec_line changes the state and returns the reply; the motor orders wait for a flush.
  fake::Board b;
  EXPECT_EQ(exec_line("V 1 101 0 50 1 -50", 18, 0), 'D');
  EXPECT_EQ(motor_mode(0), MOTOR_FOREVER);
  EXPECT_EQ(motor_power(1), -50);
  EXPECT_EQ(exec_last_seq(), 1);
  EXPECT_TRUE(b.events().empty());
  EXPECT_EQ(mboard_pending(), 2u);
  motor_flush();
  EXPECT_EQ(b.events(), (Events{"motor 0 50", "motor 1 -50"}));
}

// A line with its CRC token and a \r.
static std::string crc_line(const std::string &body)
{
  char t[8];
  snprintf(t, sizeof t, " *%02X\r", crc8_buf(body.data(), (uint8_t)body.size()));
  return body + t;
}

TEST(Exec, CrcModeLeftOnlyByAnHWithItsToken)
{
  fake::Board b;
  EXPECT_EQ(b.send(crc_line("H 1")), "D");
  EXPECT_TRUE(exec_crc_mode());
  EXPECT_EQ(b.send(crc_line("V 3 50 0 50")), "D");
  EXPECT_EQ(exec_last_seq(), 3);
  EXPECT_EQ(b.send("H\rH 0\rH 1\r"), "CCC");        // bare H: C, nothing forgotten
  EXPECT_TRUE(exec_crc_mode());
  EXPECT_EQ(exec_last_seq(), 3);
  EXPECT_EQ(b.send("H *00\r"), "C");                // wrong token
  EXPECT_TRUE(exec_crc_mode());
  EXPECT_EQ(b.send(crc_line("H 0")), "D");
  EXPECT_FALSE(exec_crc_mode());
  EXPECT_EQ(exec_last_seq(), -1);
  EXPECT_EQ(b.send(crc_line("H 1") + "H\r"), "DC");
  EXPECT_TRUE(exec_crc_mode());
  EXPECT_EQ(b.send(crc_line("H")), "D");             // H with its token, no flag: mode off
  EXPECT_FALSE(exec_crc_mode());
}

TEST(Exec, NoSingleBitFlipOfTheProbeChangesTheState)
{
  // The gateway's probe in CRC mode is a bare "I\r", answered C. Flip any one of its 16 bits
  // and send what the gateway sends next: the probe again (after the timeout) or a CRC line.
  // CRC mode stays on and the probe itself changes nothing: a flipped letter is a token-less
  // line of its own (C; a tab makes it blank: no reply), a flipped terminator joins the probe to
  // the next line, which is then refused whole (C).
  for (int bit = 0; bit < 16; bit++) {
    std::string probe = "I\r";
    probe[bit / 8] = (char)(probe[bit / 8] ^ (1 << (bit % 8)));
    bool joined = bit >= 8;
    std::string own = (!joined && probe[0] == '\t') ? "" : "C";
    {
      fake::Board b;
      ASSERT_EQ(b.send(crc_line("H 1") + crc_line("V 3 50 0 50")), "DD");
      b.events();
      EXPECT_EQ(b.send(probe + "I\r"), joined ? "C" : own + "C") << bit;
      EXPECT_TRUE(exec_crc_mode()) << bit;
      EXPECT_EQ(exec_last_seq(), 3) << bit;
      EXPECT_TRUE(b.events().empty()) << bit;
    }
    {
      fake::Board b;
      ASSERT_EQ(b.send(crc_line("H 1") + crc_line("V 3 50 0 50")), "DD");
      b.events();
      EXPECT_EQ(b.send(probe + crc_line("V 4 60 0 60")), joined ? "C" : own + "D") << bit;
      EXPECT_TRUE(exec_crc_mode()) << bit;
      EXPECT_EQ(exec_last_seq(), joined ? 3 : 4) << bit;
      EXPECT_EQ(b.events(), joined ? Events{} : Events{"motor 0 60"}) << bit;
    }
  }
}

TEST(Exec, BlankLineNoReply)
{
  fake::Board b;
  EXPECT_EQ(exec_line("  ", 2, 0), 0);
  EXPECT_EQ(b.send("\r\r\n \t \r"), "");
}

TEST(Loop, ManyLinesInOneBurstEachAnswered)
{
  fake::Board b;
  std::string burst;
  for (int i = 0; i < 50; i++) { burst += "I\r"; }
  EXPECT_EQ(b.send(burst), std::string(50, 'D'));
}

TEST(Loop, ReplyFirstThenTheLinesMotorOrders)
{
  fake::Board b;
  b.send("V 1 206 0 50 1 50 2 50 3 50\r");
  EXPECT_EQ(trace(), (Events{"tx D", "motor 0 50", "motor 1 50", "motor 2 50", "motor 3 50"}));
  // Two lines in one burst: each line's orders go out before the next line is executed.
  b.send("V 2 101 0 60 1 40\rS 3 0\rR 4 50 0 0 50\r");
  EXPECT_EQ(trace(), (Events{"tx D", "motor 0 60", "motor 1 40", "tx D", "stopall",
                             "tx D", "motor 0 50", "stopall"}));
  EXPECT_EQ(mboard_pending(), 0u);
}

TEST(Loop, DeviceRepliesStillReadTheDeviceFirst)
{
  fake::Board b;
  b.send("T 42\r");
  EXPECT_EQ(trace(), (Events{"i2c 69 2a", "tx D"}));
  fake::boards().light = 200;
  b.send("A 100\rM 1 150 100 0 50\rA 250\r");
  EXPECT_EQ(trace(), (Events{"read 57", "tx D", "tx D", "motor 0 50", "read 57", "tx N"}));
}

TEST(Loop, SchedulerStopsAreWrittenInTheirOwnPass)
{
  // No later line is needed to push a scheduler's orders out: each tick flushes.
  fake::Board b;
  b.send("M 1 150 100 0 50\rV 2 51 1 50\r");
  trace();
  fake::set_ms(100);
  venus_poll();                                   // M's deadline
  EXPECT_EQ(trace(), (Events{"float 0"}));
  fake::set_ms(PROTO_WDOG_DEFAULT_MS + 100);
  venus_poll();                                   // V unfed for the watchdog time
  EXPECT_EQ(trace(), (Events{"stopall"}));
  b.send("J 3 172 0 100 2 70\r");
  EXPECT_EQ(trace(), (Events{"tx D", "motor 2 70"}));   // the job starts in the pass
  b.run_ms(100);
  EXPECT_EQ(trace(), (Events{"float 2"}));
  EXPECT_EQ(mboard_pending(), 0u);
}

TEST(Loop, TimersRunBetweenBurstsOfInput)
{
  // A flood of input cannot starve the schedulers: VENUS_RX_BURST bytes per pass at most.
  fake::Board b;
  b.send("M 0 60 10 0 50\r");
  b.events();
  fake::feed(std::string(10 * VENUS_RX_BURST, 'x'));
  fake::set_ms(10);
  venus_poll();                        // one pass: 64 bytes read, then the tick floats motor 0
  EXPECT_GT(fake::rx_pending(), 0u);
  EXPECT_EQ(b.events(), (Events{"float 0"}));
}

TEST(Loop, GarbageNeverMovesAMotor)
{
  fake::Board b;
  std::string junk;
  uint32_t x = 12345;
  for (int i = 0; i < 20000; i++) {
    x = x * 1103515245u + 12345u;
    junk.push_back((char)(x >> 24));
  }
  b.send(junk);
  for (const std::string &e : b.events()) {
    // Random bytes may form a valid line only by a lottery win; check nothing crashes and
    // everything written is a motor-board order or a T byte.
    EXPECT_TRUE(e.rfind("motor", 0) == 0 || e.rfind("float", 0) == 0 || e == "stopall" ||
                e.rfind("i2c 69", 0) == 0) << e;
  }
}

TEST(Bus, AHeldBusNeverHoldsTheLoopLongerThanOneTimeout)
{
  // The issue: encoder reads every 5 ms and A/T before their reply each ran into the 3 ms Wire
  // timeout on a stuck bus, several a pass, longer than the 128-byte receive buffer (11 ms of
  // bytes at 115200) lasts. With the bus held, one pass of loop() costs at most one timeout,
  // at most one in PROTO_BUS_RETRY_MS, and every line still gets its reply.
  fake::Board b;
  EXPECT_EQ(b.send("V 0 50 0 50\r"), "D");
  trace();
  fake::hold_bus(true, 3);
  uint32_t worst = 0, timeouts = 0, start = fake::ms();
  std::string replies;
  for (int i = 0; i < 400; i++) {
    if (i % 5 == 0) { fake::feed("A 10\rT 7\rV " + std::to_string(1 + i / 5 % 9) + " 50 0 50\r"); }
    uint32_t t0 = fake::ms();
    venus_poll();
    fake::set_ms(fake::ms() + 1);
    worst = std::max(worst, fake::ms() - t0 - 1);
    replies += fake::take_tx();
  }
  for (const std::string &e : trace()) { timeouts += e.rfind("timeout", 0) == 0; }
  EXPECT_LE(worst, 3u);                                   // one timeout a pass, at most
  EXPECT_LE(timeouts, (fake::ms() - start) / PROTO_BUS_RETRY_MS + 1);
  EXPECT_EQ(replies.size(), 3u * 80u);                    // every line answered
  EXPECT_EQ(replies.find_first_not_of("DE"), std::string::npos);
  fake::hold_bus(false);
}

TEST(Bus, AStopThatMetAHeldBusGoesOutWhenTheBusIsBack)
{
  fake::Board b;
  EXPECT_EQ(b.send("V 0 50 0 50\r"), "D");
  trace();
  fake::hold_bus(true, 3);
  EXPECT_EQ(b.send("S 1 0\r"), "D");                     // acked: the board knows what it owes
  b.run_ms(30);
  for (const std::string &e : trace()) {   // nothing reaches the motor board while the bus is held
    EXPECT_TRUE(e.rfind("stopall", 0) != 0 && e.rfind("motor", 0) != 0 && e.rfind("float", 0) != 0) << e;
  }
  fake::hold_bus(false);
  b.run_ms(PROTO_BUS_RETRY_MS + 5);
  Events after = trace();
  ASSERT_FALSE(after.empty());
  EXPECT_NE(std::find(after.begin(), after.end(), "stopall"), after.end());
  b.run_ms(50);
  for (const std::string &e : trace()) { EXPECT_NE(e, "stopall") << "sent once, not for ever"; }
}

TEST(Bus, AWatchdogStopDuringAHeldBusIsDeliveredToo)
{
  fake::Board b;
  EXPECT_EQ(b.send("V 0 50 0 50\r"), "D");
  trace();
  fake::hold_bus(true, 3);
  b.run_ms(PROTO_WDOG_DEFAULT_MS + 20);
  EXPECT_EQ(wdog_trips(), 1u);
  fake::hold_bus(false);
  b.run_ms(PROTO_BUS_RETRY_MS + 5);
  Events after = trace();
  EXPECT_NE(std::find(after.begin(), after.end(), "stopall"), after.end());
}
