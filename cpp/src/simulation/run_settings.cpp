#include "cablerobot/simulation/run_settings.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <type_traits>

#include "cablerobot/base/format.hpp"

namespace cablerobot {

const char* to_string(RunSettingCheck check) {
  switch (check) {
    case RunSettingCheck::kPositive:
      return "positive";
    case RunSettingCheck::kNonNegative:
      return "nonnegative";
    default:
      return "none";
  }
}

void check_run_settings(const SimulationSettings& settings, const std::vector<std::string>& names,
                        const std::string& where) {
  std::string known;
  for_each_run_setting(
      [&](const auto& f) { known += (known.empty() ? "" : ", ") + std::string(f.name); });
  for (const std::string& name : names) {
    bool found = false;
    for_each_run_setting([&](const auto& f) { found = found || name == f.name; });
    if (!found)
      throw std::invalid_argument(where + " fails: unknown setting '" + name +
                                  "', expected one of " + known);
  }
  for_each_run_setting([&](const auto& f) {
    using M = std::decay_t<decltype(settings.*(f.member))>;
    if (std::find(names.begin(), names.end(), f.name) == names.end()) return;
    if constexpr (std::is_arithmetic_v<M> && !std::is_same_v<M, bool>) {
      const double value = static_cast<double>(settings.*(f.member));
      const auto fail = [&](const std::string& what) {
        throw std::invalid_argument(where + " fails: " + f.name + " must be " + what + ", got " +
                                    format_number(value));
      };
      if (f.check == RunSettingCheck::kPositive && !(value > 0.0 && std::isfinite(value)))
        fail("a finite number > 0");
      if (f.check == RunSettingCheck::kNonNegative && !(value >= 0.0 && std::isfinite(value)))
        fail("a finite number >= 0");
      if (!std::isfinite(value)) fail("a finite number");
    }
  });
}

}  // namespace cablerobot
