#include "cablerobot/simulation/scenario.hpp"

#include <toml++/toml.h>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <type_traits>

#include "cablerobot/base/format.hpp"
#include "cablerobot/control/sdre.hpp"
#include "cablerobot/control/weights.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/text_file.hpp"
#include "cablerobot/simulation/run_settings.hpp"

namespace cablerobot {
namespace {

std::string join_path(const std::string& base, const std::string& file) {
  if (file.empty() || file.front() == '/' || base.empty()) return file;
  return base + "/" + file;
}

std::string type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    default:
      return "a date/time";
  }
}

// Reads one table with a fixed set of keys, naming the file, line and field in every error.
// Bound on the integral coordinates a file can ask for (6 per body of any robot we load).
constexpr std::size_t kMaxIntegralCoordinates = 64;

class Reader {
 public:
  Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const toml::node* where, const std::string& field,
                         const std::string& what) const {
    fail_at(where, field + ": " + what);
  }

  // "<file>:<line>: <message>" (the message names the field).
  [[noreturn]] void fail_at(const toml::node* where, const std::string& message) const {
    std::string location = source_;
    if (where != nullptr && where->source().begin.line > 0)
      location += ":" + std::to_string(where->source().begin.line);
    throw ScenarioError(location + ": " + message);
  }

  void only_keys(const toml::table& table, const std::string& prefix,
                 const std::set<std::string>& allowed) const {
    for (const auto& [key, node] : table) {
      const std::string k(key.str());
      if (!allowed.count(k)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(&node, prefix + k, "unknown key (expected one of: " + list + ")");
      }
    }
  }

  const toml::table* table(const toml::table& parent, const std::string& key) const {
    const toml::node* node = parent.get(key);
    if (node == nullptr) return nullptr;
    if (!node->is_table()) fail(node, key, "expected a table, got " + type_name(*node));
    return node->as_table();
  }

  double number(const toml::node& node, const std::string& field) const {
    if (auto v = node.value<double>(); v && (node.is_floating_point() || node.is_integer())) {
      if (!std::isfinite(*v))
        fail(&node, field, "expected a finite number, got " + std::to_string(*v));
      return *v;
    }
    fail(&node, field, "expected a number, got " + type_name(node));
  }

  bool optional_number(const toml::table& t, const std::string& prefix, const std::string& key,
                       double& out) const {
    const toml::node* node = t.get(key);
    if (node == nullptr) return false;
    out = number(*node, prefix + key);
    return true;
  }

  bool optional_bool(const toml::table& t, const std::string& prefix, const std::string& key,
                     bool& out) const {
    const toml::node* node = t.get(key);
    if (node == nullptr) return false;
    if (!node->is_boolean())
      fail(node, prefix + key, "expected true or false, got " + type_name(*node));
    out = node->as_boolean()->get();
    return true;
  }

  bool optional_string(const toml::table& t, const std::string& prefix, const std::string& key,
                       std::string& out) const {
    const toml::node* node = t.get(key);
    if (node == nullptr) return false;
    if (!node->is_string()) fail(node, prefix + key, "expected a string, got " + type_name(*node));
    out = node->as_string()->get();
    return true;
  }

  Eigen::VectorXd vector(const toml::node& node, const std::string& field, int size) const {
    if (!node.is_array())
      fail(&node, field, "expected an array of " + std::to_string(size) + " numbers");
    const toml::array& a = *node.as_array();
    if (static_cast<int>(a.size()) != size)
      fail(&node, field,
           "expected " + std::to_string(size) + " numbers, got " + std::to_string(a.size()));
    Eigen::VectorXd v(size);
    for (int i = 0; i < size; ++i) v(i) = number(a[i], field + "[" + std::to_string(i) + "]");
    return v;
  }

  // A number (0 dimensions, 1 x 1), an array of numbers (1, k x 1) or an array of equally
  // long rows of numbers (2, rows x columns): the TOML's structure, not yet its sizes.
  Eigen::MatrixXd numbers(const toml::node& node, const std::string& field, int& dimensions) const {
    if (!node.is_array()) {
      dimensions = 0;
      return Eigen::MatrixXd::Constant(1, 1, number(node, field));
    }
    const toml::array& a = *node.as_array();
    const int rows = static_cast<int>(a.size());
    if (rows == 0 || !a[0].is_array()) {
      dimensions = 1;
      return vector(node, field, rows);
    }
    dimensions = 2;
    const int cols = static_cast<int>(a[0].as_array()->size());
    Eigen::MatrixXd M(rows, cols);
    for (int i = 0; i < rows; ++i)
      M.row(i) = vector(a[i], field + "[" + std::to_string(i) + "]", cols).transpose();
    return M;
  }

  // A weight or gains as given (a number, an array of numbers, an array of rows of numbers),
  // expanded by the control layer's rule (expand_weight or expand_gains, control/weights.hpp),
  // whose message is the error.
  template <class Expand>
  auto expanded(const toml::node& node, const std::string& field, int size, Expand expand) const {
    int dimensions = 0;
    const Eigen::MatrixXd given = numbers(node, field, dimensions);
    try {
      return expand(given, dimensions, size, field);
    } catch (const std::invalid_argument& error) {
      fail_at(&node, error.what());
    }
  }

 private:
  std::string source_;
};

// "\"a\", \"b\" or \"c\"": the names of an enum field's values.
template <class E>
std::string choices_text() {
  const auto& values = RunSettingChoices<E>::values;
  std::string text;
  for (std::size_t i = 0; i < values.size(); ++i)
    text += std::string(i == 0 ? "" : (i + 1 == values.size() ? " or " : ", ")) + "\"" +
            values[i].first + "\"";
  return text;
}

// One field of the run settings from `table` (run_settings.hpp: its type, key and check),
// the error naming the file, line and field, what was expected and what came.
template <class M>
void read_run_setting(const Reader& reader, const toml::table& table, const std::string& prefix,
                      const RunSetting<M>& f, SimulationSettings& s) {
  const toml::node* node = table.get(f.key);
  if (node == nullptr) return;
  const std::string field = prefix + f.key;
  M& target = s.*(f.member);
  if constexpr (std::is_same_v<M, bool>) {
    reader.optional_bool(table, prefix, f.key, target);
  } else if constexpr (std::is_enum_v<M>) {
    std::string name;
    reader.optional_string(table, prefix, f.key, name);
    for (const auto& [choice, value] : RunSettingChoices<M>::values)
      if (name == choice) {
        target = value;
        return;
      }
    reader.fail(node, field, "expected " + choices_text<M>() + ", got \"" + name + "\"");
  } else if constexpr (std::is_same_v<M, std::uint64_t>) {
    // TOML integers are signed 64-bit: 0 to 2^63 - 1.
    const auto value = node->value<std::int64_t>();
    if (!node->is_integer() || !value || *value < 0)
      reader.fail(node, field,
                  "expected an integer >= 0, got " +
                      (node->is_integer() ? std::to_string(*value) : type_name(*node)));
    target = static_cast<std::uint64_t>(*value);
  } else if constexpr (std::is_integral_v<M>) {
    const double value = reader.number(*node, field);
    // Checked before the cast: a double beyond the integer's range (1e300) casts undefined.
    const double low = f.check == RunSettingCheck::kPositive ? 1.0 : 0.0;
    if (!(value >= low) || !(value <= 1e9) || value != std::floor(value))
      reader.fail(node, field,
                  "expected an integer from " + format_number(low) + " to 1000000000, got " +
                      format_number(value));
    target = static_cast<M>(value);
  } else if constexpr (std::is_same_v<M, double>) {
    target = reader.number(*node, field);
    if (f.check == RunSettingCheck::kPositive && !(target > 0.0))
      reader.fail(node, field, "expected a positive number, got " + format_number(target));
    if (f.check == RunSettingCheck::kNonNegative && !(target >= 0.0))
      reader.fail(node, field, "expected a number >= 0, got " + format_number(target));
  } else {
    // A field of another type (constraints, initial_state) has no table in the list.
    throw std::logic_error(std::string("run setting ") + f.name + ": not readable from a file");
  }
}

// [timing] and [plant]: the fields of SimulationSettings the field list puts in them
// (run_settings.hpp), under their own names; how they combine is checked by simulate().
void read_run_tables(const Reader& reader, const toml::table& root, SimulationSettings& s) {
  for (const char* name : {"timing", "plant"}) {
    const toml::table* t = reader.table(root, name);
    if (t == nullptr) continue;
    const std::string prefix = std::string(name) + ".";
    std::set<std::string> keys;
    for_each_run_setting([&](const auto& f) {
      if (f.table != nullptr && std::string(f.table) == name) keys.insert(f.key);
    });
    reader.only_keys(*t, prefix, keys);
    for_each_run_setting([&](const auto& f) {
      if (f.table != nullptr && std::string(f.table) == name)
        read_run_setting(reader, *t, prefix, f, s);
    });
  }
}

}  // namespace

Scenario parse_scenario_toml(const std::string& text, const std::string& source,
                             const std::string& base_directory, const Robot& robot,
                             const std::vector<std::string>& other_keys) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& error) {
    std::ostringstream message;
    message << source << ":" << error.source().begin.line << ":" << error.source().begin.column
            << ": TOML syntax error: " << error.description();
    throw ScenarioError(message.str());
  }
  const Reader reader(source);
  const int n = robot.num_coordinates();
  const int m = robot.num_cables();
  Scenario scenario;
  scenario.source = source;
  std::set<std::string> top{"duration",   "output", "controller", "payload",
                            "trajectory", "timing", "plant"};
  top.insert(other_keys.begin(), other_keys.end());
  reader.only_keys(root, "", top);
  reader.optional_number(root, "", "duration", scenario.simulation.duration);
  if (root.get("duration") != nullptr && !(scenario.simulation.duration > 0.0))
    reader.fail(root.get("duration"), "duration", "expected a positive number of seconds");
  std::string output;
  if (reader.optional_string(root, "", "output", output))
    scenario.output = join_path(base_directory, output);

  // [controller]
  if (const toml::table* c = reader.table(root, "controller")) {
    const std::string p = "controller.";
    reader.only_keys(
        *c, p,
        {"type", "Q", "R", "kp", "kd", "gravity_factor_min_height", "integral", "estimator"});
    std::string type = "sdre";
    reader.optional_string(*c, p, "type", type);
    try {
      scenario.controller.type = parse_controller_type(type);
    } catch (const std::invalid_argument&) {
      reader.fail(
          c->get("type"), p + "type",
          "expected \"sdre\", \"lqr\", \"open_loop\" or \"computed_torque\", got \"" + type + "\"");
    }
    if (const toml::node* q = c->get("Q"))
      scenario.controller.Q = reader.expanded(*q, p + "Q", 2 * n, expand_weight);
    if (const toml::node* r = c->get("R"))
      scenario.controller.R = reader.expanded(*r, p + "R", m, expand_weight);
    if (const toml::node* kp = c->get("kp"))
      scenario.controller.kp = reader.expanded(*kp, p + "kp", n, expand_gains);
    if (const toml::node* kd = c->get("kd"))
      scenario.controller.kd = reader.expanded(*kd, p + "kd", n, expand_gains);
    reader.optional_number(*c, p, "gravity_factor_min_height",
                           scenario.controller.gravity_factor_min_height);
    // [controller.integral], [controller.estimator]: present means enabled (unless
    // enabled = false); the values are checked again by the controller.
    if (const toml::table* in = reader.table(*c, "integral")) {
      const std::string q = p + "integral.";
      IntegralActionSettings& integral = scenario.controller.integral;
      reader.only_keys(*in, q, {"enabled", "coordinates", "weights", "anti_windup"});
      integral.enabled = true;
      reader.optional_bool(*in, q, "enabled", integral.enabled);
      if (const toml::node* names = in->get("coordinates")) {
        if (!names->is_array() || names->as_array()->size() > kMaxIntegralCoordinates)
          reader.fail(names, q + "coordinates",
                      "expected an array of at most " + std::to_string(kMaxIntegralCoordinates) +
                          " coordinate names such as \"C.x\"");
        for (const toml::node& name : *names->as_array()) {
          if (!name.is_string())
            reader.fail(&name, q + "coordinates", "expected strings, got " + type_name(name));
          integral.coordinates.push_back(name.as_string()->get());
        }
        try {
          integral_coordinates(robot, integral.coordinates);
        } catch (const std::invalid_argument& error) {
          reader.fail(names, q + "coordinates", error.what());
        }
      }
      const int k = static_cast<int>(integral_coordinates(robot, integral.coordinates).size());
      if (const toml::node* w = in->get("weights")) {
        integral.weights = reader.expanded(*w, q + "weights", k, expand_gains);
        for (int i = 0; i < k; ++i)
          if (!(integral.weights(i) > 0.0))
            reader.fail(w, q + "weights",
                        "expected weights > 0 (a zero weight leaves the integral out of the "
                        "cost: no stabilising gain), got " +
                            format_number(integral.weights(i)) + " at entry " + std::to_string(i));
      }
      std::string mode;
      if (reader.optional_string(*in, q, "anti_windup", mode)) {
        try {
          integral.anti_windup = parse_anti_windup(mode);
        } catch (const std::invalid_argument&) {
          reader.fail(in->get("anti_windup"), q + "anti_windup",
                      "expected \"conditional\" or \"none\", got \"" + mode + "\"");
        }
      }
    }
    if (const toml::table* es = reader.table(*c, "estimator")) {
      const std::string q = p + "estimator.";
      PayloadEstimatorSettings& estimator = scenario.controller.estimator;
      reader.only_keys(*es, q, {"enabled", "forgetting_time", "prior_weight"});
      estimator.enabled = true;
      reader.optional_bool(*es, q, "enabled", estimator.enabled);
      if (reader.optional_number(*es, q, "forgetting_time", estimator.forgetting_time) &&
          !(estimator.forgetting_time > 0.0))
        reader.fail(es->get("forgetting_time"), q + "forgetting_time",
                    "expected a positive number of seconds");
      if (reader.optional_number(*es, q, "prior_weight", estimator.prior_weight) &&
          !(estimator.prior_weight >= 0.0))
        reader.fail(es->get("prior_weight"), q + "prior_weight", "expected a number >= 0");
    }
  }

  // [payload]
  if (const toml::table* pl = reader.table(root, "payload")) {
    const std::string p = "payload.";
    reader.only_keys(*pl, p, {"plant", "model"});
    reader.optional_number(*pl, p, "plant", scenario.simulation.payload);
    if (scenario.simulation.payload < 0.0)
      reader.fail(pl->get("plant"), p + "plant", "expected a mass >= 0 kg");
    scenario.model_payload_given =
        reader.optional_number(*pl, p, "model", scenario.controller.model_payload);
    if (scenario.controller.model_payload < 0.0)
      reader.fail(pl->get("model"), p + "model", "expected a mass >= 0 kg");
  }
  if (!scenario.model_payload_given)
    scenario.controller.model_payload = scenario.simulation.payload;

  // [trajectory]
  if (const toml::table* tr = reader.table(root, "trajectory")) {
    const std::string p = "trajectory.";
    std::string type = "paper_path";
    reader.optional_string(*tr, p, "type", type);
    TrajectorySpec& spec = scenario.trajectory;
    if (type == "paper_path") {
      reader.only_keys(*tr, p,
                       {"type", "rotation", "middle", "middle_offset", "middle_scale", "duration",
                        "radius", "center", "middle_file", "boundary"});
      spec.type = TrajectorySpec::Type::kPaperPath;
      reader.optional_bool(*tr, p, "rotation", spec.paper.rotation);
      std::string middle = "fixed";
      reader.optional_string(*tr, p, "middle", middle);
      if (middle == "fixed") {
        spec.paper.middle = MiddleMotion::kFixed;
      } else if (middle == "follow") {
        spec.paper.middle = MiddleMotion::kFollow;
      } else if (middle == "samples") {
        spec.paper.middle = MiddleMotion::kUser;
        std::string file;
        if (!reader.optional_string(*tr, p, "middle_file", file))
          reader.fail(tr->get("middle"), p + "middle_file",
                      "middle = \"samples\" needs middle_file (CSV of t and the 6 coordinates)");
        spec.middle_file = join_path(base_directory, file);
      } else {
        reader.fail(tr->get("middle"), p + "middle",
                    "expected \"fixed\", \"follow\" or \"samples\", got \"" + middle + "\"");
      }
      if (const toml::node* o = tr->get("middle_offset"))
        spec.paper.middle_offset = reader.vector(*o, p + "middle_offset", 3);
      reader.optional_number(*tr, p, "middle_scale", spec.paper.middle_scale);
      reader.optional_number(*tr, p, "duration", spec.paper.duration);
      if (!(spec.paper.duration > 0.0))
        reader.fail(tr->get("duration"), p + "duration", "expected a positive number of seconds");
      reader.optional_number(*tr, p, "radius", spec.paper.radius);
      if (spec.paper.radius < 0.0) reader.fail(tr->get("radius"), p + "radius", "expected >= 0 m");
      if (const toml::node* c = tr->get("center"))
        spec.paper.center = reader.vector(*c, p + "center", 3);
    } else if (type == "samples") {
      reader.only_keys(*tr, p, {"type", "file", "boundary"});
      spec.type = TrajectorySpec::Type::kSamples;
      std::string file;
      if (!reader.optional_string(*tr, p, "file", file))
        reader.fail(tr, p + "file", "type = \"samples\" needs file (CSV: t, X_1, ..., X_n)");
      spec.file = join_path(base_directory, file);
    } else {
      reader.fail(tr->get("type"), p + "type",
                  "expected \"paper_path\" or \"samples\", got \"" + type + "\"");
    }
    std::string boundary = "natural";
    if (reader.optional_string(*tr, p, "boundary", boundary)) {
      if (boundary == "natural")
        spec.boundary = SplineBoundary::kNatural;
      else if (boundary == "clamped")
        spec.boundary = SplineBoundary::kClamped;
      else
        reader.fail(tr->get("boundary"), p + "boundary",
                    "expected \"natural\" or \"clamped\", got \"" + boundary + "\"");
    }
  }

  read_run_tables(reader, root, scenario.simulation);
  return scenario;
}

Scenario read_scenario_file(const std::string& path, const Robot& robot) {
  std::string text;
  try {
    text = read_text_file(path, "scenario file", kMaxConfigFileBytes);
  } catch (const std::invalid_argument& error) {
    throw ScenarioError(error.what());
  }
  const auto slash = path.find_last_of('/');
  const std::string base = (slash == std::string::npos) ? "." : path.substr(0, slash);
  return parse_scenario_toml(text, path, base, robot);
}

TrajectoryPtr make_trajectory(const Robot& robot, const TrajectorySpec& spec) {
  if (spec.type == TrajectorySpec::Type::kSamples) {
    auto samples = read_trajectory_csv(spec.file, spec.boundary);
    if (samples->num_coordinates() != robot.num_coordinates())
      throw ScenarioError(spec.file + ": " + std::to_string(samples->num_coordinates()) +
                          " coordinates per row, robot '" + robot.description().name + "' has " +
                          std::to_string(robot.num_coordinates()));
    return samples;
  }
  PaperPathSettings paper = spec.paper;
  if (paper.middle == MiddleMotion::kUser) {
    auto middle = read_trajectory_csv(spec.middle_file, spec.boundary);
    if (middle->num_coordinates() != 6)
      throw ScenarioError(spec.middle_file +
                          ": the middle platform needs 6 coordinates per row, got " +
                          std::to_string(middle->num_coordinates()));
    paper.middle_trajectory = middle;
  }
  return make_paper_path(robot, paper);
}

}  // namespace cablerobot
