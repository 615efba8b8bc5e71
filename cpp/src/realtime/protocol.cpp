#include "cablerobot/realtime/protocol.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

// The wire format is little-endian; every target of the project (x86-64, arm64) is too.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the datagram protocol is little-endian: add byte swapping for this target");

namespace cablerobot::realtime {

const char* to_string(DecodeStatus status) {
  switch (status) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kTooShort:
      return "shorter than the 20-byte header";
    case DecodeStatus::kBadMagic:
      return "wrong magic number (not a message of this kind)";
    case DecodeStatus::kBadCount:
      return "wrong number of values for this robot";
    case DecodeStatus::kBadLength:
      return "length does not match the number of values";
    case DecodeStatus::kNotFinite:
      return "time or a value is not finite";
  }
  return "unknown status";
}

std::size_t encode_message(std::uint32_t magic, std::uint32_t sequence, double time,
                           std::uint16_t flags, const Eigen::Ref<const Eigen::VectorXd>& values,
                           MessageBuffer& buffer) {
  if (values.size() > kMaxValues)
    throw std::invalid_argument("encode_message fails: " + std::to_string(values.size()) +
                                " values, at most " + std::to_string(kMaxValues));
  const auto count = static_cast<std::uint16_t>(values.size());
  unsigned char* p = buffer.data();
  std::memcpy(p, &magic, 4);
  std::memcpy(p + 4, &sequence, 4);
  std::memcpy(p + 8, &time, 8);
  std::memcpy(p + 16, &count, 2);
  std::memcpy(p + 18, &flags, 2);
  for (int i = 0; i < count; ++i) {
    const double v = values(i);
    std::memcpy(p + kHeaderBytes + 8 * i, &v, 8);
  }
  return kHeaderBytes + 8 * static_cast<std::size_t>(count);
}

DecodeStatus decode_message(const unsigned char* data, std::size_t length,
                            std::uint32_t expected_magic, int expected_count, MessageHeader& header,
                            Eigen::Ref<Eigen::VectorXd> values) {
  if (length < kHeaderBytes) return DecodeStatus::kTooShort;
  std::uint16_t count = 0;
  std::memcpy(&header.magic, data, 4);
  std::memcpy(&header.sequence, data + 4, 4);
  std::memcpy(&header.time, data + 8, 8);
  std::memcpy(&count, data + 16, 2);
  std::memcpy(&header.flags, data + 18, 2);
  header.count = count;
  if (header.magic != expected_magic) return DecodeStatus::kBadMagic;
  if (header.count != expected_count || values.size() != expected_count)
    return DecodeStatus::kBadCount;
  if (length != kHeaderBytes + 8 * static_cast<std::size_t>(count)) return DecodeStatus::kBadLength;
  if (!std::isfinite(header.time)) return DecodeStatus::kNotFinite;
  for (int i = 0; i < count; ++i) {
    double v;
    std::memcpy(&v, data + kHeaderBytes + 8 * i, 8);
    if (!std::isfinite(v)) return DecodeStatus::kNotFinite;
    values(i) = v;
  }
  return DecodeStatus::kOk;
}

}  // namespace cablerobot::realtime
