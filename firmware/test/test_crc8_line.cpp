// test_crc8_line.cpp - CRC-8/SMBUS and the line reader.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "crc8.h"
#include "line.h"

TEST(Crc8, CheckValueOfTheCatalogue) { EXPECT_EQ(crc8_buf("123456789", 9), PROTO_CRC8_CHECK); }

TEST(Crc8, EmptyIsInit) { EXPECT_EQ(crc8_buf("", 0), PROTO_CRC8_INIT); }

TEST(Crc8, EverySingleByteChangeIsSeen)
{
  // A CRC-8 with an x^0 term catches every burst of up to 8 bits: any one changed character.
  std::string line = "M 3 150 1000 0 50 1 -100";
  uint8_t good = crc8_buf(line.data(), (uint8_t)line.size());
  for (size_t i = 0; i < line.size(); i++) {
    for (int v = 0; v < 256; v++) {
      if (v == (uint8_t)line[i]) { continue; }
      std::string bad = line;
      bad[i] = (char)v;
      ASSERT_NE(crc8_buf(bad.data(), (uint8_t)bad.size()), good) << i << " " << v;
    }
  }
}

namespace {
struct Fed {
  std::vector<std::string> lines;
  int too_long = 0;
};
Fed feed(const std::string &bytes)
{
  line_t l;
  line_init(&l);
  Fed f;
  for (char c : bytes) {
    uint8_t st = line_feed(&l, (uint8_t)c);
    if (st == LINE_READY) { f.lines.push_back(std::string(l.buf, l.len)); }
    if (st == LINE_TOO_LONG) { f.too_long++; }
  }
  return f;
}
}  // namespace

TEST(Line, AllThreeEndings)
{
  Fed f = feed("A 1\rB 2\nC 3\r\nD 4\r");
  ASSERT_EQ(f.lines.size(), 4u);
  EXPECT_EQ(f.lines[0], "A 1");
  EXPECT_EQ(f.lines[1], "B 2");
  EXPECT_EQ(f.lines[2], "C 3");
  EXPECT_EQ(f.lines[3], "D 4");
}

TEST(Line, EmptyLinesAreDropped)
{
  Fed f = feed("\r\n\n\r\rI\r\n\r\n");
  ASSERT_EQ(f.lines.size(), 1u);
  EXPECT_EQ(f.lines[0], "I");
}

TEST(Line, NothingBeforeTheTerminator)
{
  Fed f = feed("M 0 50 100 0 50");
  EXPECT_TRUE(f.lines.empty());
  EXPECT_EQ(f.too_long, 0);
}

TEST(Line, ExactlyMaxFitsOneMoreOverflowsOnce)
{
  std::string max(PROTO_LINE_MAX, 'x');
  Fed a = feed(max + "\r");
  ASSERT_EQ(a.lines.size(), 1u);
  EXPECT_EQ(a.lines[0].size(), (size_t)PROTO_LINE_MAX);
  Fed b = feed(max + "y\r");
  EXPECT_TRUE(b.lines.empty());
  EXPECT_EQ(b.too_long, 1);
  Fed c = feed(std::string(1000, 'z') + "\rI\r");
  EXPECT_EQ(c.too_long, 1);
  ASSERT_EQ(c.lines.size(), 1u);
  EXPECT_EQ(c.lines[0], "I");   // the overflow does not leak into the next line
}

TEST(Line, BinaryBytesAreKept)
{
  Fed f = feed(std::string("\x00\xff\x7f", 3) + "\r");
  ASSERT_EQ(f.lines.size(), 1u);
  EXPECT_EQ(f.lines[0], std::string("\x00\xff\x7f", 3));
}
