#include "cablerobot/base/format.hpp"

#include <sstream>

namespace cablerobot {

std::string format_number(double value, int significant) {
  std::ostringstream out;
  out.precision(significant);
  out << value;
  return out.str();
}

}  // namespace cablerobot
