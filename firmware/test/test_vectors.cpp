// test_vectors.cpp - every case of schemas/protocol/vectors.json on the core, with an exact clock.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fake_hal.h"

namespace {

enum { VSTEP_SEND, VSTEP_WAIT, VSTEP_ENC, VSTEP_LIGHT, VSTEP_RESET };
struct vec_step_t {
  int kind;
  const char *text;
  const char *reply;
  unsigned arg;
  unsigned nevents;
  unsigned first_event;
};
struct vec_case_t {
  const char *name;
  unsigned first_step;
  unsigned nsteps;
};

#include "vectors.inc"

class Vectors : public ::testing::TestWithParam<unsigned> {};

std::string show(const std::vector<std::string> &v)
{
  std::string s = "[";
  for (const auto &e : v) { s += (s.size() > 1 ? ", " : "") + e; }
  return s + "]";
}

TEST_P(Vectors, Case)
{
  const vec_case_t &c = VEC_CASES[GetParam()];
  fake::Board board;
  for (unsigned i = 0; i < c.nsteps; i++) {
    const vec_step_t &s = VEC_STEPS[c.first_step + i];
    std::vector<std::string> want(VEC_EVENTS + s.first_event, VEC_EVENTS + s.first_event + s.nevents);
    std::string got_reply;
    switch (s.kind) {
      case VSTEP_SEND:
        got_reply = board.send(std::string(s.text, s.arg));
        EXPECT_EQ(got_reply, std::string(s.reply)) << "step " << i << " sent " << s.text;
        break;
      case VSTEP_WAIT: board.run_ms(s.arg); break;
      case VSTEP_ENC: {
        std::string line = std::string("enc ") + s.text;
        ASSERT_EQ(emu_side_line(&fake::boards(), line.c_str()), EMU_SIDE_ENC);
        board.run_ms(20);
        break;
      }
      case VSTEP_LIGHT: fake::boards().light = (uint8_t)s.arg; break;
      default: FAIL() << "unknown step kind";
    }
    std::vector<std::string> got = board.events();
    EXPECT_EQ(show(got), show(want)) << "step " << i << (s.kind == VSTEP_SEND ? " sent " : " ")
                                     << s.text;
  }
}

std::string case_name(const ::testing::TestParamInfo<unsigned> &info)
{
  return VEC_CASES[info.param].name;
}

INSTANTIATE_TEST_SUITE_P(Shared, Vectors,
                         ::testing::Range(0u, (unsigned)(sizeof VEC_CASES / sizeof VEC_CASES[0])),
                         case_name);

}  // namespace
