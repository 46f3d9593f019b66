// parse_ref.cpp - the parser as it was before the line reader tokenised lines as their bytes arrived
// (commit 5b194f5): kept unchanged, with its own bitwise CRC-8, as the reference that the
// differential tests (test_parse_diff.cpp) and the fuzz target compare parse_line against.
// One rule added since, written here on the whole buffer: CRC mode's canonical spelling.
#include "parse_ref.h"
#include "../src/rom.h"

namespace parse_ref {

static uint8_t crc8_update(uint8_t crc, uint8_t byte)
{
  crc ^= byte;
  for (uint8_t i = 0; i < 8; i++) {
    crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ PROTO_CRC8_POLY) : (uint8_t)(crc << 1);
  }
  return crc;
}

static uint8_t crc8_buf(const char *buf, uint8_t len)
{
  uint8_t crc = PROTO_CRC8_INIT;
  for (uint8_t i = 0; i < len; i++) { crc = crc8_update(crc, (uint8_t)buf[i]); }
  return crc;
}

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

// Raw numbers of one line: the tokens after the letter, before any '*HH'.
#define PARSE_RAW_MAX (PROTO_PARAMS_MAX + 1)
#define PARSE_NUM_OK 0

static bool parse_is_space(char c) { return c == ' ' || c == '\t'; }

static int8_t parse_hex(char c)
{
  if (c >= '0' && c <= '9') { return (int8_t)(c - '0'); }
  if (c >= 'A' && c <= 'F') { return (int8_t)(c - 'A' + 10); }
  if (c >= 'a' && c <= 'f') { return (int8_t)(c - 'a' + 10); }
  return -1;
}

// A decimal integer: optional '-', then 1..PROTO_DIGITS_MAX digits, nothing else.
// Returns PARSE_NUM_OK, or the reply (B not a number, O too many digits to be in any range).
static char parse_number(const char *s, uint8_t n, int32_t *out)
{
  uint8_t i = 0;
  bool neg = false;
  if (n > 0 && s[0] == '-') { neg = true; i = 1; }
  if (i >= n) { return PROTO_REPLY_BAD_TOKEN; }
  for (uint8_t j = i; j < n; j++) {
    if (s[j] < '0' || s[j] > '9') { return PROTO_REPLY_BAD_TOKEN; }
  }
  if (n - i > PROTO_DIGITS_MAX) { return PROTO_REPLY_RANGE; }   // all scanned: "1234567890x" is a B
  // The first four digits in 16 bits, the rest (if any) in 32: the line is answered only after
  // it is parsed, and 32-bit multiplies are slow on the AVR.
  uint16_t head = 0;
  uint8_t end4 = (uint8_t)(n - i > 4 ? i + 4 : n);
  for (; i < end4; i++) { head = (uint16_t)(head * 10u + (uint8_t)(s[i] - '0')); }
  int32_t v = head;
  for (; i < n; i++) { v = v * 10 + (s[i] - '0'); }
  *out = neg ? -v : v;
  return PARSE_NUM_OK;
}

static bool parse_in_range(int32_t v, uint8_t kind)
{
  return v >= rom_i32(&parse_range[kind][0]) && v <= rom_i32(&parse_range[kind][1]);
}

static char parse_letter(uint8_t cmd)
{
  char c;
  rom_copy(&c, &parse_table[cmd].letter, 1);
  return c;
}

// CRC mode's canonical spelling, on the whole line: no tab; at most two spaces in front, one
// between tokens, none at the end; no token after the first starting "0<digit>" or "-0".
static bool canonical(const char *buf, uint8_t len)
{
  uint8_t lead = 0;
  while (lead < len && buf[lead] == ' ') { lead++; }
  if (lead > 2 || buf[len - 1] == ' ') { return false; }
  for (uint8_t i = 0; i < len; i++) {
    if (buf[i] == '\t') { return false; }
    if (i > lead && buf[i] == ' ' && buf[i - 1] == ' ') { return false; }
    bool starts = i > lead && buf[i - 1] == ' ' && buf[i] != ' ';
    if (starts && i + 1 < len && ((buf[i] == '0' && buf[i + 1] >= '0' && buf[i + 1] <= '9') ||
                                  (buf[i] == '-' && buf[i + 1] == '0'))) {
      return false;
    }
  }
  return true;
}

char parse_line(const char *buf, uint8_t len, bool crc_required, parse_msg_t *msg)
{
  // Find the first and the last token; the tokens in between are walked again below.
  uint8_t first = 0;
  while (first < len && parse_is_space(buf[first])) { first++; }
  if (first == len) { return PARSE_EMPTY; }
  uint8_t end = len;                                 // one past the last non-space
  while (parse_is_space(buf[end - 1])) { end--; }
  uint8_t last = end;                                // start of the last token
  while (last > first && !parse_is_space(buf[last - 1])) { last--; }

  // 2. The CRC token, only ever the last one and never the first: "*3A" alone is no command.
  msg->has_crc = false;
  if (last > first && buf[last] == '*') {
    int8_t hi = (end - last == 3) ? parse_hex(buf[last + 1]) : -1;
    int8_t lo = (end - last == 3) ? parse_hex(buf[last + 2]) : -1;
    if (hi < 0 || lo < 0) { return PROTO_REPLY_BAD_TOKEN; }
    // The body is the line before the one separator in front of '*': exactly what a sender
    // without CRC would have sent, so the gateway appends " *HH" to its legacy line.
    if (crc8_buf(buf, (uint8_t)(last - 1)) != (uint8_t)((hi << 4) | lo)) {
      return PROTO_REPLY_CHECKSUM;
    }
    msg->has_crc = true;
    end = (uint8_t)(last - 1);
    while (end > first && parse_is_space(buf[end - 1])) { end--; }
  }

  // In CRC mode every line needs its token, H included: a bit flip can turn the gateway's bare
  // probe `I` (0x49) into `H` (0x48), which must not switch CRC mode off and forget the seq.
  if (crc_required && !msg->has_crc) { return PROTO_REPLY_CHECKSUM; }
  if (crc_required && !canonical(buf, len)) { return PROTO_REPLY_CHECKSUM; }

  // 3. The command letter: one character, in the table.
  uint8_t i = first;
  while (i < end && !parse_is_space(buf[i])) { i++; }
  uint8_t cmd = PARSE_CMD_COUNT;
  parse_entry_t e;
  if (i - first == 1) {
    for (uint8_t c = 0; c < PARSE_CMD_COUNT; c++) {
      if (parse_letter(c) == buf[first]) { cmd = c; break; }
    }
  }
  if (cmd == PARSE_CMD_COUNT) { return PROTO_REPLY_UNKNOWN; }
  rom_copy(&e, &parse_table[cmd], sizeof e);
  msg->letter = e.letter;
  msg->cmd = cmd;

  // 4. Every parameter must be a number; only the first PARSE_RAW_MAX are kept, since a line
  // with more is refused with K anyway (after B, so "M x x x ..." still says B).
  int32_t raw[PARSE_RAW_MAX];
  uint8_t argc = 0;
  char worst = PARSE_NUM_OK;
  while (i < end) {
    while (i < end && parse_is_space(buf[i])) { i++; }
    uint8_t t = i;
    while (i < end && !parse_is_space(buf[i])) { i++; }
    if (i == t) { break; }
    int32_t v = 0;
    char r = parse_number(buf + t, (uint8_t)(i - t), &v);
    if (r == PROTO_REPLY_BAD_TOKEN) { return r; }
    if (r != PARSE_NUM_OK) { worst = r; }
    if (argc < PARSE_RAW_MAX) { raw[argc] = v; }
    if (argc < 255) { argc++; }
  }
  if (worst != PARSE_NUM_OK) { return worst; }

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

}  // namespace parse_ref
