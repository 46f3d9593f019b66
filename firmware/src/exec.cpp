// exec.cpp - see exec.h.
#include "exec.h"
#include "jobs.h"
#include "light.h"
#include "mboard.h"
#include "motor.h"
#include "parse.h"
#include "proto_codes.h"
#include "wdog.h"
#include "xfer.h"

static int8_t exec_seq;
static bool exec_crc;

void exec_init(void)
{
  exec_seq = -1;
  exec_crc = false;
  mboard_set_original(true);
}

// In the original format (what the original PC software speaks) a query about a running motor
// gets no reply at all, as from the original firmware: its PC waits for a move's end by
// resending I until one comes. CRC mode answers N.
static char exec_busy(void) { return exec_crc ? PROTO_REPLY_NO : 0; }

bool exec_crc_mode(void) { return exec_crc; }
int8_t exec_last_seq(void) { return exec_seq; }

static void exec_pairs(const parse_msg_t *m, uint8_t mode, uint32_t deadline)
{
  for (uint8_t i = 0; i < m->npairs; i++) { motor_set(m->motor[i], m->power[i], mode, deadline); }
}

static char exec_job(const parse_msg_t *m)
{
  job_t j;
  j.mask = 0;
  for (uint8_t i = 0; i < PROTO_MOTOR_COUNT; i++) { j.power[i] = 0; }
  if (m->cmd == PARSE_CMD_PAUSE) {
    j.kind = JOB_PAUSE;
    j.amount = (uint16_t)m->fixed[0];
  } else {
    j.kind = m->fixed[0] == 0 ? (uint8_t)JOB_TIMED : (uint8_t)JOB_ROTARY;
    j.amount = (uint16_t)m->fixed[1];
    for (uint8_t i = 0; i < m->npairs; i++) {   // a motor listed twice: the last power wins
      j.mask |= (uint8_t)(1u << m->motor[i]);
      j.power[m->motor[i]] = m->power[i];
    }
  }
  return jobs_push(&j) ? PROTO_REPLY_DONE : PROTO_REPLY_FULL;
}

// Run a checked command. Returns its reply.
static char exec_run(const parse_msg_t *m, uint32_t now)
{
  switch (m->cmd) {
    case PARSE_CMD_MOVE_TIMED:
      exec_pairs(m, MOTOR_TIMED, now + (uint32_t)m->fixed[0]);
      return PROTO_REPLY_DONE;
    case PARSE_CMD_MOVE_ROTARY:
      exec_pairs(m, MOTOR_ROTARY, 0);
      motor_rotary_start((uint32_t)m->fixed[0], now);
      return PROTO_REPLY_DONE;
    case PARSE_CMD_MOVE_FOREVER:
      exec_pairs(m, MOTOR_FOREVER, 0);
      return PROTO_REPLY_DONE;
    case PARSE_CMD_STOP:
      motor_stop_all();
      jobs_clear();
      return PROTO_REPLY_DONE;
    case PARSE_CMD_IDLE:
      return (motor_all_idle() && !jobs_busy()) ? PROTO_REPLY_DONE : exec_busy();
    case PARSE_CMD_MOTOR_IDLE:
      return motor_mode((uint8_t)m->fixed[0]) == MOTOR_IDLE ? PROTO_REPLY_DONE : exec_busy();
    case PARSE_CMD_HANDSHAKE:
      exec_seq = -1;
      exec_crc = m->nfixed > 0 && m->fixed[0] == 1;
      mboard_set_original(!exec_crc);
      wdog_set_default(exec_crc);
      return PROTO_REPLY_DONE;
    case PARSE_CMD_LIGHT: {
      uint8_t v;
      if (!light_read(&v)) { return PROTO_REPLY_BUS; }
      return v > m->fixed[0] ? PROTO_REPLY_DONE : PROTO_REPLY_NO;
    }
    case PARSE_CMD_TRANSFER:
      return xfer_byte((uint8_t)m->fixed[0]) ? PROTO_REPLY_DONE : PROTO_REPLY_BUS;
    case PARSE_CMD_JOB:
    case PARSE_CMD_PAUSE:
      return exec_job(m);
    case PARSE_CMD_FLUSH:
      jobs_flush();
      return PROTO_REPLY_DONE;
    case PARSE_CMD_WATCHDOG:
      wdog_set((uint32_t)m->fixed[0]);
      return PROTO_REPLY_DONE;
    default:
      return PROTO_REPLY_UNKNOWN;   // a table row without a case: cannot happen, answer safely
  }
}

static char exec_msg(char r, const parse_msg_t &m, uint32_t now);

char exec_line(const char *buf, uint8_t len, uint32_t now)
{
  parse_msg_t m;
  m.cmd = PARSE_CMD_COUNT;
  char r = parse_line(buf, len, exec_crc, &m);
  return exec_msg(r, m, now);
}

char exec_tokens(const char *buf, parse_tok_t *tok, uint32_t now)
{
  parse_msg_t m;
  m.cmd = PARSE_CMD_COUNT;   // the parser names the command once it has read the letter
  char r = parse_tokens(buf, tok, exec_crc, &m);
  return exec_msg(r, m, now);
}

// The parser's verdict r on a line, then the duplicate check and the command itself.
static char exec_msg(char r, const parse_msg_t &m, uint32_t now)
{
  if (r == PARSE_EMPTY) { return 0; }
  if (r != PARSE_OK) {
    // The original firmware stopped on any S line, whatever followed the letter (`S 12 0`):
    // in the original format a stop is never refused. CRC mode checks it like any line.
    if (!exec_crc && m.cmd == PARSE_CMD_STOP && r != PROTO_REPLY_UNKNOWN) {
      motor_stop_all();
      jobs_clear();
      wdog_feed(now);
      return PROTO_REPLY_DONE;
    }
    return r;
  }
  if (m.seq >= 0 && m.seq == exec_seq) { return PROTO_REPLY_DONE; }   // resend: ack only
  r = exec_run(&m, now);
  wdog_feed(now);   // a line that passed its checks: the host is there (wdog.h)
  if (m.seq >= 0 && r == PROTO_REPLY_DONE) { exec_seq = m.seq; }
  return r;
}
