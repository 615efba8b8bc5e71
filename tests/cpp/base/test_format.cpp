// The one number formatter of messages (base/format.hpp).
#include "cablerobot/base/format.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace cablerobot {
namespace {

TEST(FormatNumber, SixSignificantDigitsByDefaultAsStreamsPrint) {
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(1.0 / 3.0), "0.333333");
  EXPECT_EQ(format_number(1234567.0), "1.23457e+06");
  EXPECT_EQ(format_number(-2.5e-12), "-2.5e-12");
  EXPECT_EQ(format_number(0.99999996, kTimeDigits), "0.99999996");
  EXPECT_EQ(format_number(0.99999996), "1");
  EXPECT_EQ(format_number(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(format_number(std::nan("")), "nan");
}

}  // namespace
}  // namespace cablerobot
