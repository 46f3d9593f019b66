// test_parse_diff.cpp - differential test: the tokenising parser (parse_line, and the line reader
// + parse_tokens as the board runs them) against the previous parser (parse_ref.cpp), on random
// lines, valid lines and mutations of valid lines. Same reply for every line, and the same
// message when the line is accepted. VENUS_DIFF_LINES=N runs N lines instead of the default.
#include <gtest/gtest.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <random>
#include <string>

#include "crc8.h"
#include "line.h"
#include "parse.h"
#include "parse_ref.h"

namespace {

std::mt19937_64 rng(20261214);

uint32_t below(uint32_t n) { return (uint32_t)(rng() % n); }
bool chance(uint32_t pct) { return below(100) < pct; }

const char LETTERS[] = "MRVSIYHATJPFW";
const char ALPHABET[] = " \t-*0123456789MRVSIYHATJPFWabcdefABCDEFGxz\r\n\x00\xff+.";

std::string sep()
{
  uint32_t r = below(20);
  if (r < 16) { return " "; }
  if (r < 18) { return "  "; }
  if (r < 19) { return "\t"; }
  return " \t ";
}

std::string number()
{
  uint32_t r = below(12);
  char b[32];
  switch (r) {
    case 0: return "-";
    case 1: return std::to_string(below(10));
    case 2: return "-" + std::to_string(below(200));
    case 3: return std::to_string(below(70000));
    case 4: {   // 1..12 random digits, maybe signed
      std::string s = chance(30) ? "-" : "";
      uint32_t n = 1 + below(12);
      for (uint32_t i = 0; i < n; i++) { s += (char)('0' + below(10)); }
      return s;
    }
    case 5: snprintf(b, sizeof b, "%u", (unsigned)(999999990u + below(20))); return b;
    case 6: return "0" + std::to_string(below(100));
    default: return std::to_string((int)below(241) - 120);
  }
}

std::string crc_token(const std::string &body)
{
  char t[8];
  uint32_t r = below(20);
  uint8_t c = crc8_buf(body.data(), (uint8_t)body.size());
  if (r < 14) { snprintf(t, sizeof t, "*%02X", c); }
  else if (r < 16) { snprintf(t, sizeof t, "*%02x", c); }
  else if (r < 17) { snprintf(t, sizeof t, "*%02X", (uint8_t)(c ^ (1u << below(8)))); }
  else if (r < 18) { return "*"; }
  else if (r < 19) { snprintf(t, sizeof t, "*%X", c & 15); }
  else { snprintf(t, sizeof t, "*%02XG", c); }
  return t;
}

// A line close to the protocol: a letter, often seq and a right checksum, parameters, often a CRC.
std::string plausible()
{
  std::string s;
  if (chance(5)) { s += sep(); }
  char letter = chance(95) ? LETTERS[below(sizeof LETTERS - 1)] : (char)ALPHABET[below(sizeof ALPHABET - 1)];
  s += letter;
  if (chance(3)) { s += LETTERS[below(sizeof LETTERS - 1)]; }
  std::vector<std::string> params;
  bool seq = chance(75);
  uint32_t n = below(100) < 80 ? below(14) : below(20);
  if (chance(50)) {   // well-formed for its letter, mostly in range
    n = 0;
    seq = !strchr("IYHA", letter) && (letter != 'T' || chance(50));
    if (strchr("MRJPW", letter)) { params.push_back(std::to_string(chance(95) ? below(60001) : below(70000))); }
    if (letter == 'J') { params.insert(params.begin(), std::to_string(below(2))); }
    if (letter == 'W') { params[0] = std::to_string(5 + below(60000)); }
    if (strchr("TA", letter)) { params.push_back(std::to_string(below(270))); }
    if (letter == 'Y') { params.push_back(std::to_string(below(7))); }
    if (letter == 'H' && chance(70)) { params.push_back(std::to_string(below(3))); }
    if (strchr("MRVJ", letter)) {
      uint32_t pairs = 1 + below(6);
      for (uint32_t i = 0; i < pairs; i++) {
        params.push_back(std::to_string(chance(97) ? below(6) : below(8)));
        params.push_back(std::to_string((int)below(205) - 102));
      }
    }
  }
  for (uint32_t i = 0; i < n; i++) {
    if (chance(70)) {   // motor/power-like pairs
      params.push_back(std::to_string(chance(90) ? below(6) : below(10)));
      ++i;
      if (i < n) { params.push_back(std::to_string((int)below(231) - 115)); }
    } else {
      params.push_back(number());
    }
  }
  if (seq) {
    long sum = 0;
    for (const std::string &p : params) { sum += labs(strtol(p.c_str(), nullptr, 10)); }
    std::string chk = chance(85) ? std::to_string(sum) : std::to_string(sum + (long)below(3) - 1);
    params.insert(params.begin(), chk);
    params.insert(params.begin(), std::to_string(chance(90) ? below(10) : below(13)));
  }
  for (const std::string &p : params) { s += sep() + p; }
  if (chance(70)) { s += (chance(95) ? " " : sep()) + crc_token(s); }
  if (chance(5)) { s += sep(); }
  return s;
}

std::string random_line()
{
  std::string s;
  uint32_t n = below(100) < 90 ? below(30) : below(120);
  for (uint32_t i = 0; i < n; i++) { s += ALPHABET[below(sizeof ALPHABET - 1)]; }
  return s;
}

void mutate(std::string *s)
{
  uint32_t k = 1 + below(3);
  for (uint32_t m = 0; m < k; m++) {
    size_t n = s->size();
    uint32_t r = below(6);
    if (n == 0) { r = 3; }
    size_t at = n ? below((uint32_t)n) : 0;
    switch (r) {
      case 0: (*s)[at] = (char)((*s)[at] ^ (1u << below(8))); break;
      case 1: (*s)[at] = ALPHABET[below(sizeof ALPHABET - 1)]; break;
      case 2: s->erase(at, 1); break;
      case 3: s->insert(at, 1, ALPHABET[below(sizeof ALPHABET - 1)]); break;
      case 4: if (at + 1 < n) { std::swap((*s)[at], (*s)[at + 1]); } break;
      default: s->insert(at, s->substr(at, below(6))); break;
    }
  }
}

std::string describe(const std::string &s)
{
  std::string out;
  for (unsigned char c : s) {
    char b[8];
    if (c >= 32 && c < 127) { out += (char)c; }
    else { snprintf(b, sizeof b, "\\x%02x", c); out += b; }
  }
  return out;
}

// Same verdict; the same message when accepted.
::testing::AssertionResult same(const char *buf, uint8_t len, char r_new, const parse_msg_t &a,
                                bool crc)
{
  parse_msg_t b;
  char r_ref = parse_ref::parse_line(buf, len, crc, &b);
  std::string line(buf, len);
  if (r_new != r_ref) {
    return ::testing::AssertionFailure() << "'" << describe(line) << "' crc=" << crc << ": new "
                                         << (int)r_new << " ref " << (int)r_ref;
  }
  if (r_new != PARSE_OK) { return ::testing::AssertionSuccess(); }
  bool eq = a.letter == b.letter && a.cmd == b.cmd && a.seq == b.seq && a.has_crc == b.has_crc &&
            a.nfixed == b.nfixed && a.npairs == b.npairs;
  for (uint8_t i = 0; eq && i < a.nfixed; i++) { eq = a.fixed[i] == b.fixed[i]; }
  for (uint8_t i = 0; eq && i < a.npairs; i++) { eq = a.motor[i] == b.motor[i] && a.power[i] == b.power[i]; }
  if (!eq) { return ::testing::AssertionFailure() << "'" << describe(line) << "': messages differ"; }
  return ::testing::AssertionSuccess();
}

// Both paths: parse_line on the buffer, and the line reader fed the bytes plus a terminator.
void check(const std::string &s, uint64_t *lines)
{
  uint8_t len = (uint8_t)(s.size() > 255 ? 255 : s.size());
  for (int crc = 0; crc < 2; crc++) {
    parse_msg_t m;
    char r = parse_line(s.data(), len, crc != 0, &m);
    ASSERT_TRUE(same(s.data(), len, r, m, crc != 0));
  }
  line_t l;
  line_init(&l);
  std::string fed = s + (chance(50) ? "\r" : "\r\n");
  for (char c : fed) {
    if (line_feed(&l, (uint8_t)c) != LINE_READY) { continue; }
    for (int crc = 0; crc < 2; crc++) {
      parse_tok_t t = l.tok;   // parse_tokens uses its copy up
      parse_msg_t m;
      char r = parse_tokens(l.buf, &t, crc != 0, &m);
      ASSERT_TRUE(same(l.buf, l.len, r, m, crc != 0));
    }
    ++*lines;
  }
}

uint64_t n_lines(uint64_t dflt)
{
  const char *e = getenv("VENUS_DIFF_LINES");
  return e ? strtoull(e, nullptr, 10) : dflt;
}

}  // namespace

TEST(ParseDiff, PlausibleLines)
{
  uint64_t n = n_lines(600000), lines = 0;
  for (uint64_t i = 0; i < n; i++) { ASSERT_NO_FATAL_FAILURE(check(plausible(), &lines)); }
  EXPECT_GT(lines, n / 2);
}

TEST(ParseDiff, MutatedLines)
{
  uint64_t n = n_lines(600000), lines = 0;
  for (uint64_t i = 0; i < n; i++) {
    std::string s = plausible();
    mutate(&s);
    ASSERT_NO_FATAL_FAILURE(check(s, &lines));
  }
}

TEST(ParseDiff, RandomLines)
{
  uint64_t n = n_lines(300000), lines = 0;
  for (uint64_t i = 0; i < n; i++) { ASSERT_NO_FATAL_FAILURE(check(random_line(), &lines)); }
}

TEST(ParseDiff, AcceptsEnoughToMeanSomething)
{
  // The generator must reach the deep checks: count, checksum, ranges and acceptance.
  int replies[256] = {0};
  for (int i = 0; i < 20000; i++) {
    std::string s = plausible();
    parse_msg_t m;
    replies[(uint8_t)parse_line(s.data(), (uint8_t)s.size(), false, &m)]++;
  }
  EXPECT_GT(replies[PARSE_OK], 2000);
  for (char c : {PROTO_REPLY_UNKNOWN, PROTO_REPLY_CHECKSUM, PROTO_REPLY_BAD_TOKEN, PROTO_REPLY_COUNT,
                 PROTO_REPLY_RANGE}) {
    EXPECT_GT(replies[(uint8_t)c], 100) << c;
  }
}

TEST(Crc8, TableIsTheBitwiseDefinition)
{
  for (int b = 0; b < 256; b++) {
    for (int c = 0; c < 256; c += 17) {
      uint8_t x = (uint8_t)(c ^ b);
      for (int i = 0; i < 8; i++) { x = (x & 0x80) ? (uint8_t)((x << 1) ^ PROTO_CRC8_POLY) : (uint8_t)(x << 1); }
      ASSERT_EQ(crc8_update((uint8_t)c, (uint8_t)b), x) << c << " " << b;
    }
  }
}
