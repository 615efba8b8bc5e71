// The datagram protocol between a plant (the machine's I/O, or cablerobot-plant) and the
// controller process (cablerobot-controller); docs/embedded.md, "Protocol".
//
// One UDP datagram per message, little-endian, no padding:
//
//   offset  size  field
//        0     4  magic     uint32: 0x31535243 ("CRS1") state, 0x31545243 ("CRT1") torques
//        4     4  sequence  uint32: the plant numbers its states 1, 2, 3, ...; a torque
//                           message carries the sequence number of the state it answers
//        8     8  time      float64: the plant's time of the state [s] (the trajectory's time)
//       16     2  count     uint16: number of values (state: 2n, torques: m)
//       18     2  flags     uint16: see StateFlags / TorqueFlags
//       20  8*count values  float64: state x = [X; X'] (SI units, docs/model.md) or torques [N m]
//
// Encoding and decoding write into caller-owned buffers and allocate nothing (they run in
// the control cycle); a malformed datagram is reported by a status, not an exception.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>

namespace cablerobot::realtime {

inline constexpr std::uint32_t kStateMagic = 0x31535243u;   // "CRS1"
inline constexpr std::uint32_t kTorqueMagic = 0x31545243u;  // "CRT1"
inline constexpr std::size_t kHeaderBytes = 20;
/// Largest number of values in a message (bounds every buffer; dual_stage needs 24).
inline constexpr int kMaxValues = 256;
inline constexpr std::size_t kMaxMessageBytes = kHeaderBytes + 8 * kMaxValues;

/// Flags of a state message.
enum StateFlags : std::uint16_t {
  kStateFinal = 1,  ///< the plant ends the session after this state (the controller stops)
};
/// Flags of a torque message.
enum TorqueFlags : std::uint16_t {
  kTorqueGainHeld = 1,  ///< the gain update was late: the previous gain was used
  kTorqueSafeStop = 2,  ///< the controller stopped: these are its safe torques, the last ones
  kTorqueRefused = 4,   ///< the state was refused (docs/embedded.md): these are the safe torques
  kTorqueLimited = 8,   ///< a command beyond the motor envelope was replaced by its bound
};

/// A decoded message; `values` holds `count` values (a view into the caller's vector).
struct MessageHeader {
  std::uint32_t magic = 0;
  std::uint32_t sequence = 0;
  double time = 0.0;
  int count = 0;
  std::uint16_t flags = 0;
};

enum class DecodeStatus { kOk, kTooShort, kBadMagic, kBadCount, kBadLength, kNotFinite };
/// "ok", "shorter than the 20-byte header", ...
const char* to_string(DecodeStatus status);

using MessageBuffer = std::array<unsigned char, kMaxMessageBytes>;

/// Writes a message into `buffer`; returns its length in bytes. Allocates nothing.
/// @throws std::invalid_argument if values.size() > kMaxValues (a programming error).
std::size_t encode_message(std::uint32_t magic, std::uint32_t sequence, double time,
                           std::uint16_t flags, const Eigen::Ref<const Eigen::VectorXd>& values,
                           MessageBuffer& buffer);

/// Reads a message of `length` bytes that must have `expected_magic` and `expected_count`
/// values, into `header` and `values` (size expected_count). Allocates nothing. On anything
/// but kOk, `values` may be partly written and must not be used.
DecodeStatus decode_message(const unsigned char* data, std::size_t length,
                            std::uint32_t expected_magic, int expected_count, MessageHeader& header,
                            Eigen::Ref<Eigen::VectorXd> values);

}  // namespace cablerobot::realtime
