// The one number formatter of the library's messages (every layer uses it).
#pragma once

#include <string>

namespace cablerobot {

/// `value` with `significant` significant digits, as std::ostream prints it (shortest of
/// fixed and scientific; "inf", "nan"). Messages use the default 6, and kTimeDigits for the
/// times of integrator failures (a blow-up at 0.9999996 s is not "at t = 1").
std::string format_number(double value, int significant = 6);

/// Significant digits of a time in an integrator's message.
inline constexpr int kTimeDigits = 10;

}  // namespace cablerobot
