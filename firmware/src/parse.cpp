// parse.cpp - see parse.h for the order of the checks.
#include "parse.h"
#include "crc8.h"
#include "rom.h"

struct parse_entry_t {
  char letter;
  uint8_t seq;        // proto_seq_t
  uint8_t nfixed;     // fixed parameters after seq and checksum
  uint8_t kind[2];    // their proto_value_t
  uint8_t last_opt;   // the last fixed parameter may be left out
  uint8_t pairs;      // (motor power) pairs follow
};

#define PARSE_ROW(letter, name, seq, nfixed, p0, p1, lastopt, pairs) \
  {letter, seq, nfixed, {(uint8_t)(p0), (uint8_t)(p1)}, lastopt, pairs},
static const parse_entry_t parse_table[PARSE_CMD_COUNT] VENUS_ROM = {PROTO_COMMANDS(PARSE_ROW)};
#undef PARSE_ROW

#define PARSE_RANGE(name, lo, hi) {lo, hi},
static const int32_t parse_range[PROTO_V_COUNT][2] VENUS_ROM = {PROTO_VALUES(PARSE_RANGE)};
#undef PARSE_RANGE

// Largest sum the checksum can be compared with; bigger sums saturate here and never match.
#define PARSE_SUM_CAP 1000000000L

// A token's number status, in order of precedence: any B beats any O.
#define PARSE_TOK_NUM 0       // a decimal integer: optional '-', then 1..PROTO_DIGITS_MAX digits
#define PARSE_TOK_LONG 1      // a '-' and digits only, but more than PROTO_DIGITS_MAX of them: O
#define PARSE_TOK_BAD 2       // anything else: B

static bool parse_is_space(char c) { return c == ' ' || c == '\t'; }

// Leading spaces a canonical line may have (the gateway's encoder picks 0..2 to spell a line
// whose likely damage changes its CRC; see services/arduino_gateway/protocol.py).
#define PARSE_LEAD_MAX 2

static int8_t parse_hex(char c)
{
  if (c >= '0' && c <= '9') { return (int8_t)(c - '0'); }
  if (c >= 'A' && c <= 'F') { return (int8_t)(c - 'A' + 10); }
  if (c >= 'a' && c <= 'f') { return (int8_t)(c - 'a' + 10); }
  return -1;
}

static bool parse_in_range(int32_t v, uint8_t kind)
{
  return v >= rom_i32(&parse_range[kind][0]) && v <= rom_i32(&parse_range[kind][1]);
}

char parse_letter(uint8_t cmd)
{
  char c;
  rom_copy(&c, &parse_table[cmd].letter, 1);
  return c;
}

void parse_tok_init(parse_tok_t *t)
{
  t->pos = 0;
  t->ntok = 0;
  t->in_tok = false;
  t->crc = PROTO_CRC8_INIT;
  t->crc_sp = PROTO_CRC8_INIT;
  t->crc_last = PROTO_CRC8_INIT;
  t->cmd = PARSE_CMD_COUNT;
  t->worst = PARSE_TOK_NUM;
  t->worst_prev = PARSE_TOK_NUM;
  t->lead = 0;
  t->first_c = 0;
  t->canon = true;
}

// The token that has just ended (by a separator, or by the end of the line).
static void parse_tok_close(parse_tok_t *t)
{
  t->in_tok = false;
  uint8_t k = (uint8_t)(t->ntok - 1);
  if (k == 0) { return; }   // the command letter: parse_tok_put has looked it up
  uint8_t st = t->bad || t->ndig == 0 ? PARSE_TOK_BAD
             : t->ndig > PROTO_DIGITS_MAX ? PARSE_TOK_LONG : PARSE_TOK_NUM;
  if (k - 1 < PARSE_RAW_MAX) { t->raw[k - 1] = st == PARSE_TOK_NUM ? (t->neg ? -t->v : t->v) : 0; }
  t->worst_prev = t->worst;
  if (st > t->worst) { t->worst = st; }
}

void parse_tok_put(parse_tok_t *t, uint8_t c)
{
  if (parse_is_space((char)c)) {
    // Canonical spelling: up to PARSE_LEAD_MAX spaces in front, then exactly one space between
    // two tokens, no tab (a space after the last token is seen by parse_tokens).
    if (c != ' ') {
      t->canon = false;
    } else if (t->ntok == 0) {
      if (t->lead < 255) { t->lead++; }
      if (t->lead > PARSE_LEAD_MAX) { t->canon = false; }
    } else if (!t->in_tok) {
      t->canon = false;
    }
    if (t->in_tok) { parse_tok_close(t); }
    t->crc_sp = t->crc;
  } else {
    if (!t->in_tok) {   // a token starts
      t->in_tok = true;
      t->crc_last = t->crc_sp;
      t->last_start = t->pos;
      t->last_len = 0;
      t->ndig = 0;
      t->neg = false;
      t->bad = false;
      t->v = 0;
      t->first_c = c;
      if (t->ntok < 255) { t->ntok++; }
    } else if (t->ntok > 1 && t->last_len == 1) {
      // A number spelt with a zero in front ("05", "-0", "-07", "00"): not canonical.
      if ((t->first_c == '0' && c >= '0' && c <= '9') || (t->first_c == '-' && c == '0')) { t->canon = false; }
    }
    if (t->ntok == 1 && t->last_len == 0) {
      // The letter: looked up now, while the rest of the line is still on the wire.
      t->cmd = PARSE_CMD_COUNT;
      for (uint8_t i = 0; i < PARSE_CMD_COUNT; i++) {
        if (parse_letter(i) == (char)c) { t->cmd = i; break; }
      }
    } else if (t->ntok == 1 && t->last_len == 1) {
      t->cmd = PARSE_CMD_COUNT;   // more than one character: no command
    }
    if (c >= '0' && c <= '9') {
      if (t->ndig < PROTO_DIGITS_MAX) { t->v = t->v * 10 + (int32_t)(c - '0'); }
      if (t->ndig <= PROTO_DIGITS_MAX) { t->ndig++; }
    } else if (c == '-' && t->last_len == 0) {
      t->neg = true;
    } else {
      t->bad = true;
    }
    if (t->last_len < 255) { t->last_len++; }
  }
  t->crc = crc8_update(t->crc, c);
  t->pos++;
}

char parse_tokens(const char *buf, parse_tok_t *t, bool crc_required, parse_msg_t *msg)
{
  bool trailing = t->ntok > 0 && !t->in_tok;   // the line ends in a separator
  if (t->in_tok) { parse_tok_close(t); }
  // 1. Blank.
  if (t->ntok == 0) { return PARSE_EMPTY; }

  // 2. The CRC token, only ever the last one and never the first: "*3A" alone is no command.
  // The body it covers is the line before the one separator in front of '*': exactly what a
  // sender without CRC would have sent, so the gateway appends " *HH" to its legacy line.
  uint8_t argc = (uint8_t)(t->ntok - 1);
  uint8_t worst = t->worst;
  msg->has_crc = false;
  if (t->ntok >= 2 && buf[t->last_start] == '*') {
    int8_t hi = t->last_len == 3 ? parse_hex(buf[t->last_start + 1]) : -1;
    int8_t lo = t->last_len == 3 ? parse_hex(buf[t->last_start + 2]) : -1;
    if (hi < 0 || lo < 0) { return PROTO_REPLY_BAD_TOKEN; }
    if (t->crc_last != (uint8_t)((hi << 4) | lo)) { return PROTO_REPLY_CHECKSUM; }
    msg->has_crc = true;
    argc--;
    worst = t->worst_prev;
  }

  // In CRC mode every line needs its token, H included: a bit flip can turn the gateway's bare
  // probe `I` (0x49) into `H` (0x48), which must not switch CRC mode off and forget the seq.
  if (crc_required && !msg->has_crc) { return PROTO_REPLY_CHECKSUM; }

  // In CRC mode the line must also be spelt canonically: at most PARSE_LEAD_MAX spaces in front,
  // one space between tokens and none after the last, numbers without a zero in front ("05",
  // "-0"). The legacy checksum cannot see a sign (|-50| = |50|), so a dropped '-' is caught by
  // the CRC-8 alone; a second change that leaves the command as it was (a doubled space, "0"
  // doubled into "00", '-' turned into '0' or ' ') then gave the CRC a 1-in-256 chance of
  // passing a command with a flipped sign (1.5 per million copies under 5 % byte drops, 1 %
  // corruption and 1 % doubled bytes: one wrong command in 10^4 over such a radio). Such a line
  // is damaged, not a request: C, resend.
  if (crc_required && (!t->canon || trailing)) { return PROTO_REPLY_CHECKSUM; }

  // 3. The command letter.
  uint8_t cmd = t->cmd;
  if (cmd == PARSE_CMD_COUNT) { return PROTO_REPLY_UNKNOWN; }
  parse_entry_t e;
  rom_copy(&e, &parse_table[cmd], sizeof e);
  msg->letter = e.letter;
  msg->cmd = cmd;

  // 4. Every parameter must be a number (B before O: "M x x x ..." says B).
  if (worst == PARSE_TOK_BAD) { return PROTO_REPLY_BAD_TOKEN; }
  if (worst == PARSE_TOK_LONG) { return PROTO_REPLY_RANGE; }
  const int32_t *raw = t->raw;

  // 5. Parameter count: [seq chk] fixed... [(motor power)...].
  bool has_seq = (e.seq == PROTO_SEQ_REQUIRED);
  if (e.seq == PROTO_SEQ_OPTIONAL) {
    if (argc == e.nfixed + 2) { has_seq = true; }
    else if (argc != e.nfixed) { return PROTO_REPLY_COUNT; }
  }
  uint8_t head = (uint8_t)((has_seq ? 2 : 0) + e.nfixed);
  uint8_t nfixed = e.nfixed;
  uint8_t npairs = 0;
  if (e.pairs) {
    if (argc < head) { return PROTO_REPLY_COUNT; }
    uint8_t rest = (uint8_t)(argc - head);
    if ((rest & 1) || rest < 2 * PROTO_PAIRS_MIN || rest > 2 * PROTO_PAIRS_MAX) {
      return PROTO_REPLY_COUNT;
    }
    npairs = (uint8_t)(rest / 2);
  } else if (argc != head) {
    if (!(e.last_opt && argc + 1 == head)) { return PROTO_REPLY_COUNT; }
    nfixed--;
  }

  // 6. The original checksum: sum of the absolute values of everything after it.
  uint8_t k = 0;
  msg->seq = -1;
  if (has_seq) {
    int32_t sum = 0;
    for (uint8_t j = 2; j < argc; j++) {
      int32_t a = raw[j] < 0 ? -raw[j] : raw[j];
      sum = (sum + a > PARSE_SUM_CAP) ? PARSE_SUM_CAP : sum + a;
    }
    if (sum != raw[1]) { return PROTO_REPLY_CHECKSUM; }
    if (!parse_in_range(raw[0], PROTO_V_SEQ)) { return PROTO_REPLY_RANGE; }
    msg->seq = (int8_t)raw[0];
    k = 2;
  }

  // 7. Ranges, then copy out.
  msg->nfixed = nfixed;
  for (uint8_t j = 0; j < nfixed; j++, k++) {
    if (!parse_in_range(raw[k], e.kind[j])) { return PROTO_REPLY_RANGE; }
    msg->fixed[j] = raw[k];
  }
  msg->npairs = npairs;
  for (uint8_t j = 0; j < npairs; j++, k += 2) {
    if (!parse_in_range(raw[k], PROTO_PAIR_MOTOR) || !parse_in_range(raw[k + 1], PROTO_PAIR_POWER)) {
      return PROTO_REPLY_RANGE;
    }
    msg->motor[j] = (uint8_t)raw[k];
    msg->power[j] = (int8_t)raw[k + 1];
  }
  return PARSE_OK;
}

char parse_line(const char *buf, uint8_t len, bool crc_required, parse_msg_t *msg)
{
  parse_tok_t t;
  parse_tok_init(&t);
  for (uint8_t i = 0; i < len; i++) { parse_tok_put(&t, (uint8_t)buf[i]); }
  return parse_tokens(buf, &t, crc_required, msg);
}
