// Argument parsing shared by the executables in cpp/apps: numbers with a clear message.
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace cablerobot::apps {

/// A finite number > 0 (or >= 0 with allow_zero) from `text`, for option `option`.
/// @throws std::invalid_argument "<option> must be ..., got '<text>'".
inline double positive_number(const std::string& option, const std::string& text,
                              bool allow_zero = false) {
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &end);
  const bool ok = !text.empty() && end == text.c_str() + text.size() && errno == 0 &&
                  std::isfinite(value) && (allow_zero ? value >= 0.0 : value > 0.0);
  if (!ok)
    throw std::invalid_argument(option + " must be a finite number " +
                                (allow_zero ? ">= 0" : "> 0") + ", got '" + text + "'");
  return value;
}

}  // namespace cablerobot::apps
