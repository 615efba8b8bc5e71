// The one number formatter of the library's messages (every layer uses it).
#pragma once

#include <string>

namespace cablerobot {

/// `value` with `significant` significant digits, as std::ostream prints it (shortest of
/// fixed and scientific; "inf", "nan"). Messages use the default 6; 17 round-trips a double.
std::string format_number(double value, int significant = 6);

}  // namespace cablerobot
