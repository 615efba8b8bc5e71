// The datagram protocol (cablerobot/realtime/protocol.hpp): the documented byte layout, a
// round trip, and every malformed datagram reported by its status.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "cablerobot/realtime/protocol.hpp"

namespace cablerobot::realtime {
namespace {

TEST(Protocol, LayoutIsTheDocumentedOne) {
  Eigen::VectorXd v(3);
  v << 1.5, -2.0, 1e-300;
  MessageBuffer buffer{};
  const std::size_t length = encode_message(kStateMagic, 7u, 0.25, kStateFinal, v, buffer);
  ASSERT_EQ(length, 20u + 3 * 8u);
  // Independent reading of the fields at their documented offsets (little-endian).
  EXPECT_EQ(std::memcmp(buffer.data(), "CRS1", 4), 0);
  EXPECT_EQ(buffer[4], 7);
  EXPECT_EQ(buffer[5] | buffer[6] | buffer[7], 0);
  double time;
  std::memcpy(&time, buffer.data() + 8, 8);
  EXPECT_EQ(time, 0.25);
  EXPECT_EQ(buffer[16], 3);
  EXPECT_EQ(buffer[17], 0);
  EXPECT_EQ(buffer[18], 1);  // kStateFinal
  double second;
  std::memcpy(&second, buffer.data() + 28, 8);
  EXPECT_EQ(second, -2.0);
}

TEST(Protocol, RoundTrip) {
  Eigen::VectorXd v = Eigen::VectorXd::LinSpaced(24, -1.0, 1.0), out(24);
  MessageBuffer buffer{};
  const std::size_t length = encode_message(kTorqueMagic, 123456u, 3.5, kTorqueGainHeld, v, buffer);
  MessageHeader header;
  ASSERT_EQ(decode_message(buffer.data(), length, kTorqueMagic, 24, header, out),
            DecodeStatus::kOk);
  EXPECT_EQ(header.sequence, 123456u);
  EXPECT_EQ(header.time, 3.5);
  EXPECT_EQ(header.flags, kTorqueGainHeld);
  EXPECT_EQ(out, v);
}

TEST(Protocol, MalformedDatagramsAreReported) {
  Eigen::VectorXd v = Eigen::VectorXd::Ones(4), out(4);
  MessageBuffer buffer{};
  MessageHeader header;
  std::size_t length = encode_message(kStateMagic, 1u, 0.0, 0, v, buffer);
  EXPECT_EQ(decode_message(buffer.data(), 19, kStateMagic, 4, header, out),
            DecodeStatus::kTooShort);
  EXPECT_EQ(decode_message(buffer.data(), length, kTorqueMagic, 4, header, out),
            DecodeStatus::kBadMagic);
  Eigen::VectorXd five(5);
  EXPECT_EQ(decode_message(buffer.data(), length, kStateMagic, 5, header, five),
            DecodeStatus::kBadCount);
  EXPECT_EQ(decode_message(buffer.data(), length - 1, kStateMagic, 4, header, out),
            DecodeStatus::kBadLength);
  v(2) = std::numeric_limits<double>::quiet_NaN();
  length = encode_message(kStateMagic, 1u, 0.0, 0, v, buffer);
  EXPECT_EQ(decode_message(buffer.data(), length, kStateMagic, 4, header, out),
            DecodeStatus::kNotFinite);
  EXPECT_STREQ(to_string(DecodeStatus::kNotFinite), "time or a value is not finite");
  EXPECT_THROW(
      encode_message(kStateMagic, 1u, 0.0, 0, Eigen::VectorXd::Zero(kMaxValues + 1), buffer),
      std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot::realtime
