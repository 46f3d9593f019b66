// test_parse.cpp - the parser's fields, its checks and their order.
#include <gtest/gtest.h>

#include <string>

#include "crc8.h"
#include "parse.h"

namespace {
char parse(const std::string &s, parse_msg_t *m, bool crc = false)
{
  return parse_line(s.data(), (uint8_t)s.size(), crc, m);
}
char parse(const std::string &s, bool crc = false)
{
  parse_msg_t m;
  return parse(s, &m, crc);
}
std::string crc(const std::string &body)
{
  char t[8];
  snprintf(t, sizeof t, " *%02X", crc8_buf(body.data(), (uint8_t)body.size()));
  return body + t;
}
}  // namespace

TEST(Parse, TableMatchesTheLetters)
{
  EXPECT_EQ(parse_letter(PARSE_CMD_MOVE_TIMED), 'M');
  EXPECT_EQ(parse_letter(PARSE_CMD_WATCHDOG), 'W');
  EXPECT_EQ(PARSE_CMD_COUNT, 13);
}

TEST(Parse, MoveTimedFields)
{
  parse_msg_t m;
  ASSERT_EQ(parse("M 3 1151 1000 0 50 1 -100", &m), PARSE_OK);
  EXPECT_EQ(m.letter, 'M');
  EXPECT_EQ(m.seq, 3);
  EXPECT_EQ(m.nfixed, 1);
  EXPECT_EQ(m.fixed[0], 1000);
  ASSERT_EQ(m.npairs, 2);
  EXPECT_EQ(m.motor[0], 0);
  EXPECT_EQ(m.power[0], 50);
  EXPECT_EQ(m.motor[1], 1);
  EXPECT_EQ(m.power[1], -100);
  EXPECT_FALSE(m.has_crc);
}

TEST(Parse, NumbersOfEveryLengthKeepTheirValue)
{
  // 1 to 9 digits (the first four are read in 16 bits, the rest in 32), with and without '-'.
  parse_msg_t m;
  ASSERT_EQ(parse("M 1 60050 60000 0 -50", &m), PARSE_OK);
  EXPECT_EQ(m.fixed[0], 60000);
  EXPECT_EQ(m.power[0], -50);
  ASSERT_EQ(parse("M 1 000060051 000060000 1 -0050", &m), PARSE_OK);   // 9 digits, leading zeros
  EXPECT_EQ(m.fixed[0], 60000);
  EXPECT_EQ(m.power[0], -50);
  ASSERT_EQ(parse("M 1 9 9 0 0", &m), PARSE_OK);
  EXPECT_EQ(m.fixed[0], 9);
  ASSERT_EQ(parse("M 1 10002 9999 2 -1", &m), PARSE_OK);
  EXPECT_EQ(m.fixed[0], 9999);
  EXPECT_EQ(m.power[0], -1);
  EXPECT_EQ(parse("M 1 60051 60001 0 50"), PROTO_REPLY_RANGE);
  EXPECT_EQ(parse("M 1 60050 -60000 0 50"), PROTO_REPLY_RANGE);
  EXPECT_EQ(parse("V 0 999999999 0 999999999"), PROTO_REPLY_RANGE);
  EXPECT_EQ(parse("V 0 1000000000 0 50"), PROTO_REPLY_RANGE);           // 10 digits
}

TEST(Parse, ChecksumIsTheSumOfAbsoluteValuesAfterIt)
{
  EXPECT_EQ(parse("V 0 101 0 -50 1 50"), PARSE_OK);
  EXPECT_EQ(parse("V 0 1 0 -50 1 50"), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse("S 9 0"), PARSE_OK);
  EXPECT_EQ(parse("S 9 -0"), PARSE_OK);
  EXPECT_EQ(parse("S 9 1"), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse("V 0 999999999 0 999999999"), PROTO_REPLY_RANGE);   // sums saturate safely
}

TEST(Parse, QueriesCarryNoSeq)
{
  parse_msg_t m;
  ASSERT_EQ(parse("Y 4", &m), PARSE_OK);
  EXPECT_EQ(m.seq, -1);
  EXPECT_EQ(m.fixed[0], 4);
  ASSERT_EQ(parse("A 120", &m), PARSE_OK);
  EXPECT_EQ(m.fixed[0], 120);
  ASSERT_EQ(parse("I", &m), PARSE_OK);
  EXPECT_EQ(m.cmd, PARSE_CMD_IDLE);
}

TEST(Parse, HandshakeFlagIsOptional)
{
  parse_msg_t m;
  ASSERT_EQ(parse("H", &m), PARSE_OK);
  EXPECT_EQ(m.nfixed, 0);
  ASSERT_EQ(parse("H 1", &m), PARSE_OK);
  EXPECT_EQ(m.nfixed, 1);
  EXPECT_EQ(m.fixed[0], 1);
  EXPECT_EQ(parse("H 1 1"), PROTO_REPLY_COUNT);
}

TEST(Parse, TransferBothForms)
{
  parse_msg_t m;
  ASSERT_EQ(parse("T 7", &m), PARSE_OK);
  EXPECT_EQ(m.seq, -1);
  EXPECT_EQ(m.fixed[0], 7);
  ASSERT_EQ(parse("T 4 7 7", &m), PARSE_OK);
  EXPECT_EQ(m.seq, 4);
  EXPECT_EQ(m.fixed[0], 7);
  EXPECT_EQ(parse("T 4 7"), PROTO_REPLY_COUNT);
}

TEST(Parse, JobFields)
{
  parse_msg_t m;
  ASSERT_EQ(parse("J 2 210 1 200 2 -3 3 1", &m), PARSE_OK);
  EXPECT_EQ(m.fixed[0], 1);
  EXPECT_EQ(m.fixed[1], 200);
  EXPECT_EQ(m.npairs, 2);
  EXPECT_EQ(m.power[0], -3);
}

TEST(Parse, BlankIsEmpty)
{
  EXPECT_EQ(parse(""), PARSE_EMPTY);
  EXPECT_EQ(parse("   \t "), PARSE_EMPTY);
}

TEST(Parse, ExtraSpacesAreSeparators)
{
  EXPECT_EQ(parse("  M  0 150   100 0 50  "), PARSE_OK);
  EXPECT_EQ(parse("Y\t2"), PARSE_OK);
}

TEST(Parse, Numbers)
{
  EXPECT_EQ(parse("Y 007"), PROTO_REPLY_RANGE);   // 7 is no motor; but it is a number
  EXPECT_EQ(parse("Y 05"), PARSE_OK);
  EXPECT_EQ(parse("Y -0"), PARSE_OK);
  EXPECT_EQ(parse("Y +1"), PROTO_REPLY_BAD_TOKEN);
  EXPECT_EQ(parse("Y 1e2"), PROTO_REPLY_BAD_TOKEN);
  EXPECT_EQ(parse("Y 0x1"), PROTO_REPLY_BAD_TOKEN);
  EXPECT_EQ(parse("Y 123456789"), PROTO_REPLY_RANGE);
  EXPECT_EQ(parse("Y 1234567890"), PROTO_REPLY_RANGE);
  EXPECT_EQ(parse("Y 12345678901234567890x"), PROTO_REPLY_BAD_TOKEN);
}

TEST(Parse, OrderOfChecks)
{
  EXPECT_EQ(parse("Q x"), PROTO_REPLY_UNKNOWN);               // U before B
  EXPECT_EQ(parse("S x"), PROTO_REPLY_BAD_TOKEN);             // B before K
  EXPECT_EQ(parse("S 1 2 3 x"), PROTO_REPLY_BAD_TOKEN);
  EXPECT_EQ(parse("Y 99999999999"), PROTO_REPLY_RANGE);       // too many digits is a range error
  EXPECT_EQ(parse("Y 99999999999 1"), PROTO_REPLY_RANGE);     //   found while reading, before K
  EXPECT_EQ(parse("V 0 1 0 200"), PROTO_REPLY_CHECKSUM);      // C before O
  EXPECT_EQ(parse("V 12 200 0 200"), PROTO_REPLY_RANGE);
  EXPECT_EQ(parse(crc("Q") + "x"), PROTO_REPLY_BAD_TOKEN);    // malformed CRC token first
}

TEST(Parse, PairsLimits)
{
  EXPECT_EQ(parse("V 0 0"), PROTO_REPLY_COUNT);
  EXPECT_EQ(parse("V 0 21 0 1 1 1 2 1 3 1 4 1 5 1"), PARSE_OK);
  EXPECT_EQ(parse("V 0 22 0 1 1 1 2 1 3 1 4 1 5 1 0 1"), PROTO_REPLY_COUNT);
}

TEST(Parse, CrcTokenChecked)
{
  parse_msg_t m;
  ASSERT_EQ(parse(crc("M 1 150 100 0 50"), &m), PARSE_OK);
  EXPECT_TRUE(m.has_crc);
  EXPECT_EQ(m.fixed[0], 100);
  std::string lower = crc("I");
  for (char &c : lower) { c = (char)tolower(c); }
  lower[0] = 'I';
  EXPECT_EQ(parse(lower), PARSE_OK);
  std::string bad = crc("M 1 150 100 0 50");
  bad[2] = '2';
  EXPECT_EQ(parse(bad), PROTO_REPLY_CHECKSUM);
}

TEST(Parse, CrcRequiredInCrcMode)
{
  EXPECT_EQ(parse("I", true), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse(crc("I"), true), PARSE_OK);
  EXPECT_EQ(parse("Q", true), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse("HH", true), PROTO_REPLY_CHECKSUM);
}

TEST(Parse, HandshakeNeedsItsTokenInCrcMode)
{
  // A bare H in CRC mode would let one bit flip of the probe I (0x49 -> 0x48) leave CRC mode.
  EXPECT_EQ(parse("H", true), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse("H 0", true), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse("H 1", true), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse(" H\t", true), PROTO_REPLY_CHECKSUM);
  parse_msg_t m;
  ASSERT_EQ(parse(crc("H"), &m, true), PARSE_OK);
  EXPECT_EQ(m.cmd, PARSE_CMD_HANDSHAKE);
  EXPECT_EQ(m.nfixed, 0);
  ASSERT_EQ(parse(crc("H 0"), &m, true), PARSE_OK);
  EXPECT_EQ(m.fixed[0], 0);
  ASSERT_EQ(parse(crc("H 1"), &m, true), PARSE_OK);
  EXPECT_EQ(m.fixed[0], 1);
  // Outside CRC mode the token stays optional: the original PC software's bare H, and the
  // gateway's H 1 *HH, which is valid in both modes.
  EXPECT_EQ(parse("H"), PARSE_OK);
  EXPECT_EQ(parse("H 1"), PARSE_OK);
  EXPECT_EQ(parse(crc("H 1")), PARSE_OK);
  std::string bad = crc("H 1");
  bad[2] = '0';                                       // "H 0 *HH" with H 1's CRC
  EXPECT_EQ(parse(bad), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse(bad, true), PROTO_REPLY_CHECKSUM);
}

TEST(Parse, CrcBodyIsTheLegacyLine)
{
  // The token goes after exactly one space; the CRC covers what precedes that space.
  std::string body = "S 4 0";
  EXPECT_EQ(parse(crc(body)), PARSE_OK);
  EXPECT_EQ(parse(crc(body + " ")), PARSE_OK);        // a trailing space is part of the body
  std::string two = crc(body);
  two.insert(body.size(), " ");                       // "S 4 0  *HH": body becomes "S 4 0 "
  EXPECT_EQ(parse(two), PROTO_REPLY_CHECKSUM);
}

TEST(Parse, CrcModeRequiresTheCanonicalSpelling)
{
  // The legacy checksum cannot see a sign, so a dropped '-' is left to the CRC-8 alone; any
  // second change that keeps the command (a doubled space, "0" doubled into "00", '-' turned
  // into '0') then passed a flipped sign one time in 256. In CRC mode such spellings are C.
  const char *good[] = {"V 5 207 0 20 1 -39 2 -47 3 95", " V 5 207 0 20 1 -39 2 -47 3 95",
                        "  V 5 207 0 20 1 -39 2 -47 3 95", "V 1 0 0 0", "Y 0", "I"};
  for (const char *g : good) {
    EXPECT_EQ(parse(crc(g), true), PARSE_OK) << g;
    EXPECT_EQ(parse(crc(g)), PARSE_OK) << g;
  }
  const char *odd[] = {"   V 5 207 0 20 1 -39 2 -47 3 95",   // three spaces in front
                       "V  5 207 0 20 1 -39 2 -47 3 95",     // two between tokens
                       "V 5 207 0 20 1 -39 2 -47 3 95 ",     // one after the last
                       "V 5 207 0 20\t1 -39 2 -47 3 95",     // a tab
                       "V 1 242 00 84 1 43 2 67 3 42",       // "0" doubled
                       "V 5 207 0 20 1 039 2 -47 3 95",      // '-' turned into '0'
                       "V 5 0207 0 20 1 -39 2 -47 3 95",
                       "V 1 0 0 -0", "Y 05", "Y -0"};
  for (const char *o : odd) {
    EXPECT_EQ(parse(crc(o), true), PROTO_REPLY_CHECKSUM) << o;   // its CRC is right: refused all the same
    EXPECT_NE(parse(crc(o)), PROTO_REPLY_CHECKSUM) << o;         // the original format keeps them
  }
  EXPECT_EQ(parse(crc("S 4 0 ")), PARSE_OK);                       // "S 4 0  *HH", the CRC of "S 4 0 "
  EXPECT_EQ(parse(crc("S 4 0 "), true), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse(crc("A 82"), true), PARSE_OK);      // "A 82 *01": a token with a 0 in front is no number
}

TEST(Parse, CrcModeRefusesTheDamagedCopyThatRan)
{
  // A copy damaged by the fault relay's model (5 % drops, 1 % corruption, 1 % doubled bytes)
  // that the CRC-8 and the legacy checksum both passed: "V 1 242 0 84 1 43 2 -67 3 42 *24" lost
  // its '-' and doubled a '0', and ran with motor 2 at +67. (The gateway's encoder covers the
  // other kind, a lost '-' and a token digit changed: tests/gateway/test_protocol.py.)
  EXPECT_EQ(parse("V 1 242 00 84 1 43 2 67 3 42 *24", true), PROTO_REPLY_CHECKSUM);
  EXPECT_EQ(parse("V 1 242 00 84 1 43 2 67 3 42 *24"), PARSE_OK);
}
