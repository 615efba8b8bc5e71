// Robot files (TOML, docs/robot-file.md): the one parser used by C++ and Python.
//
// Every error is a RobotFileError "<file>:<line>: <field>: <what was expected>, got <what
// came>", with <field> a path such as "bodies 'C'.mass", "cables 'q3'.route[1]" or
// "rings[0].radius" (array indices count from 0).
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/base/format.hpp"

#include <toml++/toml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cablerobot/model/text_file.hpp"

namespace cablerobot {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr const char* kGroundName = "ground";
constexpr double kPi = 3.14159265358979323846;

std::string in_quotes(const std::string& text) { return "'" + text + "'"; }

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string index_field(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

// What a node holds, for the "got ..." part of a message.
std::string describe(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      return "the string \"" + std::string(node.as_string()->get()) + "\"";
    case toml::node_type::integer:
      return "the integer " + std::to_string(node.as_integer()->get());
    case toml::node_type::floating_point:
      return "the number " + format_number(node.as_floating_point()->get());
    case toml::node_type::boolean:
      return std::string("the boolean ") + (node.as_boolean()->get() ? "true" : "false");
    case toml::node_type::array: {
      const auto n = node.as_array()->size();
      return "an array of " + std::to_string(n) + (n == 1 ? " element" : " elements");
    }
    case toml::node_type::table:
      return "a table";
    case toml::node_type::date:
    case toml::node_type::time:
    case toml::node_type::date_time:
      return "a date/time";
    default:
      return "nothing";
  }
}

// Levenshtein distance, for "did you mean" hints.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string closest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = 3;  // suggest only near misses
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  return best;
}

std::string list(const std::vector<std::string>& names, std::size_t max_names = 40) {
  std::string out;
  for (std::size_t i = 0; i < names.size() && i < max_names; ++i) {
    out += (i ? ", " : "") + names[i];
  }
  if (names.size() > max_names) out += ", ...";
  return out;
}

enum class Sign { any, positive, non_negative };

struct NamedPoint {
  int body;
  Vector3d position;
};

class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const toml::source_region& where, const std::string& field,
                         const std::string& message) const {
    std::string location = source_;
    if (where.begin.line > 0) location += ":" + std::to_string(where.begin.line);
    throw RobotFileError(location + ": " + (field.empty() ? "" : field + ": ") + message);
  }
  [[noreturn]] void fail(const toml::node& where, const std::string& field,
                         const std::string& message) const {
    fail(where.source(), field, message);
  }
  [[noreturn]] void expected(const toml::node& node, const std::string& field,
                             const std::string& what) const {
    fail(node, field, "expected " + what + ", got " + describe(node));
  }

  void check_keys(const toml::table& table, const std::string& path,
                  std::initializer_list<const char*> allowed) const {
    std::vector<std::string> names(allowed.begin(), allowed.end());
    for (auto&& [key, node] : table) {
      const std::string k(key.str());
      if (std::find(names.begin(), names.end(), k) != names.end()) continue;
      const std::string hint = closest(k, names);
      fail(key.source().begin.line > 0 ? key.source() : node.source(), join(path, k),
           "unknown key" +
               (hint.empty() ? std::string() : "; did you mean " + in_quotes(hint) + "?") +
               " (allowed here: " + list(names) + ")");
    }
  }

  const toml::node& require(const toml::table& table, const std::string& path,
                            const std::string& key, const std::string& what) const {
    const toml::node* node = table.get(key);
    if (node == nullptr) fail(table.source(), join(path, key), "missing (expected " + what + ")");
    return *node;
  }

  std::string string(const toml::node& node, const std::string& field) const {
    const auto* s = node.as_string();
    if (s == nullptr) expected(node, field, "a string");
    return std::string(s->get());
  }

  std::string name(const toml::node& node, const std::string& field) const {
    std::string s = string(node, field);
    if (s.empty()) expected(node, field, "a non-empty name");
    return s;
  }

  double number(const toml::node& node, const std::string& field, Sign sign,
                const std::string& unit) const {
    const std::string what = std::string(sign == Sign::positive       ? "a positive number"
                                         : sign == Sign::non_negative ? "a number >= 0"
                                                                      : "a number") +
                             (unit.empty() ? "" : " (" + unit + ")");
    double value = 0.0;
    if (const auto* f = node.as_floating_point()) {
      value = f->get();
    } else if (const auto* i = node.as_integer()) {
      value = static_cast<double>(i->get());
    } else {
      expected(node, field, what);
    }
    if (!std::isfinite(value)) expected(node, field, "a finite number");
    if ((sign == Sign::positive && !(value > 0.0)) ||
        (sign == Sign::non_negative && !(value >= 0.0))) {
      fail(node, field, "expected " + what + ", got " + format_number(value));
    }
    check_magnitude(node, field, sign, unit, value);
    return value;
  }

  // No value a robot can use lies outside these (kMaxMagnitude, kMinPositive).
  void check_magnitude(const toml::node& node, const std::string& field, Sign sign,
                       const std::string& unit, double value) const {
    const std::string units = unit.empty() ? "" : " " + unit;
    if (std::abs(value) > kMaxMagnitude) {
      fail(node, field,
           "expected a magnitude of at most " + format_number(kMaxMagnitude) + units + ", got " +
               format_number(value));
    }
    if (sign == Sign::positive && value < kMinPositive) {
      fail(node, field,
           "expected at least " + format_number(kMinPositive) + units + ", got " +
               format_number(value));
    }
  }

  long long integer(const toml::node& node, const std::string& field, long long minimum,
                    long long maximum) const {
    const auto* i = node.as_integer();
    const std::string what =
        "an integer from " + std::to_string(minimum) + " to " + std::to_string(maximum);
    if (i == nullptr) expected(node, field, what);
    if (i->get() < minimum || i->get() > maximum) expected(node, field, what);
    return i->get();
  }

  // At most `maximum` entries of [[key]] (the bounds of robot_file.hpp).
  void check_count(const toml::table& root, const std::string& key, std::size_t count,
                   int maximum) const {
    if (count > static_cast<std::size_t>(maximum)) {
      fail(
          root.get(key) ? root.get(key)->source() : root.source(), key,
          "expected at most " + std::to_string(maximum) + " entries, got " + std::to_string(count));
    }
  }

  template <int N>
  Eigen::Matrix<double, N, 1> vector(const toml::node& node, const std::string& field,
                                     const std::string& unit) const {
    const std::string what =
        "an array of " + std::to_string(N) + " numbers" + (unit.empty() ? "" : " (" + unit + ")");
    const auto* array = node.as_array();
    if (array == nullptr || static_cast<int>(array->size()) != N) expected(node, field, what);
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) {
      v[i] = number(*array->get(i), index_field(field, i), Sign::any, unit);
    }
    return v;
  }

  // 3 numbers (principal moments) or a 3 x 3 nested array; symmetric, and positive
  // definite (semi-definite with allow_zero), principal moments obeying the triangle
  // inequality.
  Matrix3d inertia(const toml::node& node, const std::string& field, bool allow_zero,
                   const std::string& unit) const {
    const std::string what =
        "3 numbers (the diagonal) or a 3x3 array [[..], [..], [..]] (" + unit + ")";
    const auto* array = node.as_array();
    if (array == nullptr || array->size() != 3) expected(node, field, what);
    Matrix3d inertia = Matrix3d::Zero();
    if (array->get(0)->is_array()) {
      for (int i = 0; i < 3; ++i) {
        const auto* row = array->get(i)->as_array();
        if (row == nullptr || row->size() != 3) {
          expected(*array->get(i), index_field(field, i), "a row of 3 numbers (" + unit + ")");
        }
        for (int j = 0; j < 3; ++j) {
          inertia(i, j) =
              number(*row->get(j), index_field(index_field(field, i), j), Sign::any, unit);
        }
      }
    } else {
      for (int i = 0; i < 3; ++i) {
        inertia(i, i) = number(*array->get(i), index_field(field, i),
                               allow_zero ? Sign::non_negative : Sign::positive, unit);
      }
    }
    const double scale = inertia.cwiseAbs().maxCoeff();
    if ((inertia - inertia.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale) {
      fail(node, field, "expected a symmetric matrix, got one with entries [i][j] != [j][i]");
    }
    if (scale == 0.0) {
      if (allow_zero) return inertia;
      fail(node, field, "expected a positive definite inertia, got zero");
    }
    Eigen::SelfAdjointEigenSolver<Matrix3d> eig(inertia, Eigen::EigenvaluesOnly);
    const Vector3d moments = eig.eigenvalues();
    const std::string moments_text = format_number(moments[0]) + ", " + format_number(moments[1]) +
                                     ", " + format_number(moments[2]);
    if (allow_zero ? moments.minCoeff() < -1e-12 * scale : moments.minCoeff() <= 0.0) {
      fail(node, field,
           std::string("expected a symmetric positive ") + (allow_zero ? "semi-" : "") +
               "definite inertia, got principal moments " + moments_text);
    }
    const double slack = 1e-9 * moments.sum();
    for (int i = 0; i < 3; ++i) {
      if (moments[i] > moments[(i + 1) % 3] + moments[(i + 2) % 3] + slack) {
        fail(node, field,
             "expected principal moments obeying the triangle inequality (each at most the "
             "sum of the other two, as for every rigid body), got " +
                 moments_text);
      }
    }
    return inertia;
  }

  // [[name]]: an array of tables (absent = empty).
  std::vector<const toml::table*> tables(const toml::table& root, const std::string& key) const {
    std::vector<const toml::table*> out;
    const toml::node* node = root.get(key);
    if (node == nullptr) return out;
    const auto* array = node->as_array();
    if (array == nullptr) expected(*node, key, "an array of tables ([[" + key + "]] entries)");
    for (std::size_t i = 0; i < array->size(); ++i) {
      const auto* table = array->get(i)->as_table();
      if (table == nullptr) expected(*array->get(i), index_field(key, i), "a table");
      out.push_back(table);
    }
    return out;
  }

  const toml::table* table(const toml::table& root, const std::string& path,
                           const std::string& key) const {
    const toml::node* node = root.get(key);
    if (node == nullptr) return nullptr;
    const auto* t = node->as_table();
    if (t == nullptr) expected(*node, join(path, key), "a table ([" + join(path, key) + "])");
    return t;
  }

  // "cables 'q3'" when the entry has a usable name, else "cables[2]".
  std::string entry_path(const toml::table& entry, const std::string& array, std::size_t i) const {
    const toml::node* n = entry.get("name");
    if (n != nullptr && n->is_string() && !n->as_string()->get().empty()) {
      return array + " " + in_quotes(std::string(n->as_string()->get()));
    }
    return index_field(array, i);
  }

  RobotDescription parse(const toml::table& root);

 private:
  int body_index(const toml::node& node, const std::string& field) const {
    const std::string body = string(node, field);
    if (body == kGroundName) return kGround;
    const auto it = body_indices_.find(body);
    if (it == body_indices_.end()) {
      std::vector<std::string> known{kGroundName};
      for (const auto& entry : body_names_) known.push_back(entry);
      fail(node, field, "unknown body " + in_quotes(body) + " (known bodies: " + list(known) + ")");
    }
    return it->second;
  }

  void add_point(const toml::node& where, const std::string& field, const std::string& name,
                 int body, const Vector3d& position) {
    if (points_.count(name)) {
      fail(where, field,
           "point " + in_quotes(name) + " is defined twice (first at line " +
               std::to_string(point_lines_[name]) + ")");
    }
    points_[name] = {body, position};
    point_lines_[name] = where.source().begin.line;
    point_names_.push_back(name);
  }

  Motor motor(const toml::table& table, const std::string& path, const Motor* defaults) const;

  std::string source_;
  std::map<std::string, int> body_indices_;
  std::vector<std::string> body_names_;
  std::map<std::string, NamedPoint> points_;
  std::map<std::string, toml::source_index> point_lines_;
  std::vector<std::string> point_names_;
};

Motor Parser::motor(const toml::table& table, const std::string& path,
                    const Motor* defaults) const {
  check_keys(table, path,
             {"drum_radius", "rotor_inertia", "damping", "stall_torque", "free_speed"});
  Motor motor = defaults ? *defaults : Motor();
  struct Field {
    const char* key;
    double Motor::*member;
    Sign sign;
    const char* unit;
  };
  const Field fields[] = {{"drum_radius", &Motor::drum_radius, Sign::positive, "m"},
                          {"rotor_inertia", &Motor::rotor_inertia, Sign::non_negative, "kg m^2"},
                          {"damping", &Motor::damping, Sign::non_negative, "N m s/rad"},
                          {"stall_torque", &Motor::stall_torque, Sign::positive, "N m"},
                          {"free_speed", &Motor::free_speed, Sign::positive, "rad/s"}};
  for (const Field& f : fields) {
    const toml::node* node = table.get(f.key);
    if (node != nullptr) {
      motor.*(f.member) = number(*node, join(path, f.key), f.sign, f.unit);
    } else if (defaults == nullptr) {
      fail(table.source(), join(path, f.key),
           std::string("missing (expected ") +
               (f.sign == Sign::positive ? "a positive number" : "a number >= 0") + " (" + f.unit +
               "); there is no default [motor] table to take it from)");
    }
  }
  return motor;
}

RobotDescription Parser::parse(const toml::table& root) {
  check_keys(root, "",
             {"name", "description", "gravity", "bodies", "rings", "points", "motor", "cables",
              "limits", "payload", "tensions", "pulleys"});
  RobotDescription d;
  d.source = source_;
  d.name = name(require(root, "", "name", "a non-empty string"), "name");
  if (const toml::node* node = root.get("description"))
    d.description = string(*node, "description");
  if (const toml::node* node = root.get("gravity"))
    d.gravity = vector<3>(*node, "gravity", "m/s^2");

  // Bodies, in coordinate order.
  const auto bodies = tables(root, "bodies");
  if (bodies.empty()) {
    fail(root.source(), "bodies", "missing (expected at least one [[bodies]] table)");
  }
  check_count(root, "bodies", bodies.size(), kMaxBodies);
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const toml::table& t = *bodies[b];
    const std::string path = entry_path(t, "bodies", b);
    check_keys(t, path, {"name", "mass", "inertia", "home", "com", "dofs"});
    Body body;
    body.name = name(require(t, path, "name", "a non-empty string"), join(path, "name"));
    if (body.name == kGroundName) {
      fail(*t.get("name"), join(path, "name"),
           "expected a body name, got 'ground' (reserved for the fixed platform)");
    }
    if (body_indices_.count(body.name)) {
      fail(*t.get("name"), join(path, "name"),
           "body " + in_quotes(body.name) + " is defined twice");
    }
    body.mass = number(require(t, path, "mass", "a positive number (kg)"), join(path, "mass"),
                       Sign::positive, "kg");
    body.inertia = inertia(require(t, path, "inertia", "3 numbers or a 3x3 array (kg m^2)"),
                           join(path, "inertia"), false, "kg m^2");
    if (const toml::node* node = t.get("com")) body.com = vector<3>(*node, join(path, "com"), "m");
    if (const toml::node* node = t.get("dofs")) {
      static const char* const kNames[6] = {"x", "y", "z", "psi", "theta", "phi"};
      const auto* list = node->as_array();
      if (list == nullptr || list->empty() || list->size() > 6) {
        expected(*node, join(path, "dofs"),
                 "an array of 1 to 6 of \"x\", \"y\", \"z\", \"psi\", \"theta\", \"phi\"");
      }
      body.dofs.fill(false);
      for (std::size_t i = 0; i < list->size(); ++i) {
        const std::string field = index_field(join(path, "dofs"), i);
        const std::string dof = string(*list->get(i), field);
        int found = -1;
        for (int j = 0; j < 6; ++j) {
          if (dof == kNames[j]) found = j;
        }
        if (found < 0) {
          expected(*list->get(i), field, "one of \"x\", \"y\", \"z\", \"psi\", \"theta\", \"phi\"");
        }
        if (body.dofs[found]) expected(*list->get(i), field, "each coordinate once");
        body.dofs[found] = true;
      }
    }
    if (const toml::node* node = t.get("home")) {
      body.home = vector<6>(*node, join(path, "home"), "m, m, m, rad, rad, rad");
      if (std::abs(std::cos(body.home[4])) < 1e-6) {
        fail(*node, index_field(join(path, "home"), 4),
             "expected a pitch theta away from +-pi/2, got " + format_number(body.home[4]) +
                 " (gimbal lock: the roll-pitch-yaw coordinates are singular there)");
      }
    }
    body_indices_[body.name] = static_cast<int>(b);
    body_names_.push_back(body.name);
    d.bodies.push_back(body);
  }

  // Named points: rings first, then explicit points.
  const auto rings = tables(root, "rings");
  for (std::size_t i = 0; i < rings.size(); ++i) {
    const toml::table& t = *rings[i];
    const std::string path = index_field("rings", i);
    check_keys(t, path, {"body", "prefix", "count", "radius", "start_deg", "step_deg", "z"});
    const int body =
        body_index(require(t, path, "body", "a body name or 'ground'"), join(path, "body"));
    const std::string prefix =
        name(require(t, path, "prefix", "a non-empty string"), join(path, "prefix"));
    const long long count = integer(require(t, path, "count", "an integer >= 1"),
                                    join(path, "count"), 1, kMaxRingCount);
    if (point_names_.size() + static_cast<std::size_t>(count) >
        static_cast<std::size_t>(kMaxPoints)) {
      fail(t, join(path, "count"),
           "expected at most " + std::to_string(kMaxPoints) +
               " named points in all, got more with this ring");
    }
    const double radius = number(require(t, path, "radius", "a number >= 0 (m)"),
                                 join(path, "radius"), Sign::non_negative, "m");
    const toml::node* start_node = t.get("start_deg");
    const toml::node* step_node = t.get("step_deg");
    const toml::node* z_node = t.get("z");
    const double start =
        start_node ? number(*start_node, join(path, "start_deg"), Sign::any, "deg") : 0.0;
    const double step = step_node ? number(*step_node, join(path, "step_deg"), Sign::any, "deg")
                                  : 360.0 / static_cast<double>(count);
    const double z = z_node ? number(*z_node, join(path, "z"), Sign::any, "m") : 0.0;
    for (long long k = 0; k < count; ++k) {
      const double angle = (start + step * static_cast<double>(k)) * kPi / 180.0;
      add_point(t, path, prefix + std::to_string(k + 1), body,
                Vector3d(radius * std::cos(angle), radius * std::sin(angle), z));
    }
  }
  const auto points = tables(root, "points");
  if (point_names_.size() + points.size() > static_cast<std::size_t>(kMaxPoints)) {
    fail(root.get("points")->source(), "points",
         "expected at most " + std::to_string(kMaxPoints) + " named points in all, got " +
             std::to_string(point_names_.size() + points.size()) + " (rings included)");
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    const toml::table& t = *points[i];
    const std::string path = entry_path(t, "points", i);
    check_keys(t, path, {"name", "body", "position"});
    const std::string point =
        name(require(t, path, "name", "a non-empty string"), join(path, "name"));
    const int body =
        body_index(require(t, path, "body", "a body name or 'ground'"), join(path, "body"));
    const Vector3d position = vector<3>(require(t, path, "position", "an array of 3 numbers (m)"),
                                        join(path, "position"), "m");
    add_point(*t.get("name"), join(path, "name"), point, body, position);
  }

  // Motors: a default for every cable, each cable may override some of its fields.
  std::optional<Motor> default_motor;
  if (const toml::table* t = table(root, "", "motor")) default_motor = motor(*t, "motor", nullptr);

  const auto cables = tables(root, "cables");
  check_count(root, "cables", cables.size(), kMaxCables);
  std::map<std::string, bool> cable_names;
  std::map<std::string, const toml::node*> weighted_cables;  // their "mu" nodes
  for (std::size_t k = 0; k < cables.size(); ++k) {
    const toml::table& t = *cables[k];
    const std::string path = entry_path(t, "cables", k);
    check_keys(t, path, {"name", "route", "motor", "min_tension", "max_tension", "ea", "ca", "mu"});
    Cable cable;
    if (const toml::node* n = t.get("ea")) {  // elasticity (docs/elastic.md)
      cable.axial_stiffness = number(*n, join(path, "ea"), Sign::positive, "N");
    }
    if (const toml::node* n = t.get("ca")) {
      if (!cable.axial_stiffness) {
        fail(*n, join(path, "ca"), "expected with an \"ea\" (damping of a rigid cable)");
      }
      cable.axial_damping = number(*n, join(path, "ca"), Sign::non_negative, "N s");
    }
    if (const toml::node* n = t.get("min_tension")) {
      cable.min_tension = number(*n, join(path, "min_tension"), Sign::non_negative, "N");
    }
    if (const toml::node* n = t.get("max_tension")) {
      cable.max_tension = number(*n, join(path, "max_tension"), Sign::positive, "N");
    }
    cable.name = name(require(t, path, "name", "a non-empty string"), join(path, "name"));
    if (cable_names.count(cable.name)) {
      fail(*t.get("name"), join(path, "name"),
           "cable " + in_quotes(cable.name) + " is defined twice");
    }
    cable_names[cable.name] = true;
    const std::string route_field = join(path, "route");
    const toml::node& route_node =
        require(t, path, "route", "an array of at least two point names");
    const auto* route = route_node.as_array();
    if (route == nullptr) expected(route_node, route_field, "an array of at least two point names");
    if (route->size() > static_cast<std::size_t>(kMaxRouteWaypoints)) {
      expected(route_node, route_field,
               "at most " + std::to_string(kMaxRouteWaypoints) + " waypoints, got " +
                   std::to_string(route->size()));
    }
    if (route->size() < 2) {
      expected(route_node, route_field,
               "at least two waypoints (the winch on the ground and a point on a body)");
    }
    bool touches_body = false;
    for (std::size_t i = 0; i < route->size(); ++i) {
      const std::string field = index_field(route_field, i);
      const std::string point = string(*route->get(i), field);
      const auto it = points_.find(point);
      if (it == points_.end()) {
        const std::string hint = closest(point, point_names_);
        fail(*route->get(i), field,
             "unknown point " + in_quotes(point) +
                 (hint.empty() ? std::string() : "; did you mean " + in_quotes(hint) + "?") +
                 " (known points: " + list(point_names_) + ")");
      }
      if (i == 0 && it->second.body != kGround) {
        fail(*route->get(i), field,
             "expected the first waypoint on the ground (the winch), got " + in_quotes(point) +
                 " on body " + in_quotes(d.bodies[it->second.body].name));
      }
      if (i > 0 && cable.route.back().label == point) {
        fail(*route->get(i), field,
             "expected a point other than the previous waypoint, got " + in_quotes(point) +
                 " again (a zero-length segment)");
      }
      touches_body = touches_body || it->second.body != kGround;
      Waypoint w;
      w.body = it->second.body;
      w.position = it->second.position;
      w.label = point;
      cable.route.push_back(w);
    }
    if (!touches_body) {
      expected(route_node, route_field, "a route through at least one point on a moving body");
    }
    if (const toml::node* n = t.get("mu")) {  // cable weight (docs/sag.md)
      const std::string field = join(path, "mu");
      cable.mass_per_length = number(*n, field, Sign::non_negative, "kg/m");
      const std::size_t last = cable.route.size() - 1;
      bool one_span = cable.route[last].body != kGround;
      for (std::size_t i = 0; i < last; ++i) one_span = one_span && cable.route[i].body == kGround;
      if (cable.mass_per_length > 0.0 && !one_span) {
        fail(*n, field,
             "a cable with weight is modelled over one free span, from its last ground point to "
             "its last waypoint on a body; cable " +
                 in_quotes(cable.name) + " runs over " + std::to_string(cable.route.size()) +
                 " waypoints with a moving one before the last (give it mu = 0)");
      }
      if (cable.mass_per_length > 0.0) weighted_cables[cable.name] = n;
    }
    if (const toml::table* m = table(t, path, "motor")) {
      cable.motor = motor(*m, join(path, "motor"), default_motor ? &*default_motor : nullptr);
    } else if (default_motor) {
      cable.motor = *default_motor;
    } else {
      fail(t.source(), join(path, "motor"),
           "missing (expected a [cables.motor] table or a default [motor] table)");
    }
    d.cables.push_back(cable);
  }

  // Pulleys (docs/pulleys.md): a swivel pulley at a cable's first waypoint (on the ground, the
  // winch side), one per cable.
  const auto pulleys = tables(root, "pulleys");
  check_count(root, "pulleys", pulleys.size(), kMaxCables);
  for (std::size_t j = 0; j < pulleys.size(); ++j) {
    const toml::table& t = *pulleys[j];
    const std::string path = index_field("pulleys", j);
    check_keys(t, path, {"cable", "radius", "axis", "waypoint"});
    const std::string cable_field = join(path, "cable");
    const toml::node& cable_node = require(t, path, "cable", "the name of a cable");
    const std::string cable_name = string(cable_node, cable_field);
    Cable* carried = nullptr;
    std::vector<std::string> cable_list;
    for (Cable& cable : d.cables) {
      cable_list.push_back(cable.name);
      if (cable.name == cable_name) carried = &cable;
    }
    if (carried == nullptr) {
      const std::string hint = closest(cable_name, cable_list);
      fail(cable_node, cable_field,
           "unknown cable " + in_quotes(cable_name) +
               (hint.empty() ? std::string() : "; did you mean " + in_quotes(hint) + "?") +
               " (known cables: " + list(cable_list) + ")");
    }
    // The waypoint: the route's first (the winch's swivel pulley, the default) or an inner
    // one by its label (a pulley on the ground or a moving body, wrapping in the plane of its
    // neighbours).
    int at = 0;
    if (const toml::node* w = t.get("waypoint")) {
      const std::string wfield = join(path, "waypoint");
      const std::string label = string(*w, wfield);
      std::vector<std::string> labels;
      at = -1;
      for (std::size_t i = 0; i < carried->route.size(); ++i) {
        labels.push_back(carried->route[i].label);
        if (at < 0 && carried->route[i].label == label) at = static_cast<int>(i);
      }
      if (at < 0 || at == static_cast<int>(carried->route.size()) - 1) {
        fail(*w, wfield,
             "expected a waypoint of the route of cable " + in_quotes(cable_name) +
                 " other than its last (the pulley's centre), got " + in_quotes(label) +
                 " (the route: " + list(labels) + ")");
      }
    }
    const bool taken =
        at == 0 ? carried->pulley.has_value()
                : std::any_of(carried->route_pulleys.begin(), carried->route_pulleys.end(),
                              [&](const RoutePulley& rp) { return rp.waypoint == at; });
    if (taken) {
      fail(cable_node, cable_field,
           "cable " + in_quotes(cable_name) +
               " has a pulley already at this waypoint (one per "
               "waypoint)");
    }
    if (at > 0) {
      const bool next_to = (at == 1 && carried->pulley) ||
                           std::any_of(carried->route_pulleys.begin(), carried->route_pulleys.end(),
                                       [&](const RoutePulley& rp) {
                                         return rp.waypoint == at - 1 || rp.waypoint == at + 1;
                                       });
      if (next_to) {
        fail(t.source(), join(path, "waypoint"),
             "cable " + in_quotes(cable_name) + " has a pulley at the waypoint before or after " +
                 in_quotes(carried->route[at].label) +
                 " already (a pulley's neighbours must be points)");
      }
      if (t.get("axis") != nullptr) {
        fail(*t.get("axis"), join(path, "axis"),
             "a pulley at an inner waypoint has no axis (it wraps in the plane of its two "
             "neighbours); leave the axis out");
      }
      RoutePulley rp;
      rp.waypoint = at;
      rp.radius = number(require(t, path, "radius", "a positive number (m)"), join(path, "radius"),
                         Sign::positive, "m");
      auto& list_ = carried->route_pulleys;
      list_.insert(std::upper_bound(list_.begin(), list_.end(), rp,
                                    [](const RoutePulley& x, const RoutePulley& y) {
                                      return x.waypoint < y.waypoint;
                                    }),
                   rp);
      continue;
    }
    if (!carried->route_pulleys.empty() && carried->route_pulleys.front().waypoint == 1) {
      fail(t.source(), path,
           "cable " + in_quotes(cable_name) +
               " has a pulley at its second waypoint already (a pulley's neighbours must be "
               "points)");
    }
    CablePulley pulley;
    pulley.radius = number(require(t, path, "radius", "a positive number (m)"),
                           join(path, "radius"), Sign::positive, "m");
    const std::string axis_field = join(path, "axis");
    const toml::node& axis_node = require(t, path, "axis", "an array of 3 numbers");
    pulley.axis = vector<3>(axis_node, axis_field, "");
    if (!(pulley.axis.stableNorm() > 0.0)) {
      fail(axis_node, axis_field,
           "expected a non-zero direction (the cable's direction into the pulley along its "
           "swivel axis), got [" +
               format_number(pulley.axis[0]) + ", " + format_number(pulley.axis[1]) + ", " +
               format_number(pulley.axis[2]) + "]");
    }
    pulley.axis = pulley.axis.stableNormalized();
    carried->pulley = pulley;
  }
  for (const Cable& cable : d.cables) {  // sag over a pulley is not modelled (docs/sag.md)
    const auto weighted = weighted_cables.find(cable.name);
    if (cable.pulley && weighted != weighted_cables.end()) {
      fail(*weighted->second, "cables " + in_quotes(cable.name) + ".mu",
           "a cable with weight over a pulley is not modelled (the free span leaves the pulley "
           "along the catenary's tangent); give cable " +
               in_quotes(cable.name) + " mu = 0 or no pulley");
    }
  }

  if (const toml::table* t = table(root, "", "limits")) {
    check_keys(*t, "limits",
               {"min_tension", "max_tension", "min_cable_distance", "max_tracking_error"});
    if (const toml::node* n = t->get("min_tension")) {
      d.limits.min_tension = number(*n, "limits.min_tension", Sign::non_negative, "N");
    }
    if (const toml::node* n = t->get("max_tension")) {
      d.limits.max_tension = number(*n, "limits.max_tension", Sign::positive, "N");
    }
    if (const toml::node* n = t->get("min_cable_distance")) {
      d.limits.min_cable_distance =
          number(*n, "limits.min_cable_distance", Sign::non_negative, "m");
    }
    if (const toml::node* n = t->get("max_tracking_error")) {
      d.limits.max_tracking_error = number(*n, "limits.max_tracking_error", Sign::positive, "m");
    }
  }

  if (const toml::table* t = table(root, "", "tensions")) {
    check_keys(*t, "tensions", {"method"});
    if (const toml::node* n = t->get("method")) {
      const std::string method = string(*n, "tensions.method");
      try {
        d.tension_method = parse_tension_method(method, "tensions.method");
      } catch (const std::invalid_argument&) {
        expected(*n, "tensions.method", "\"qp\", \"closed_form\" or \"nearest\"");
      }
    }
  }

  d.payload.body = static_cast<int>(d.bodies.size()) - 1;  // default: the last body
  if (const toml::table* t = table(root, "", "payload")) {
    check_keys(*t, "payload", {"body", "inertia_per_kg", "position"});
    const toml::node& body_node = require(*t, "payload", "body", "the name of a moving body");
    const int body = body_index(body_node, "payload.body");
    if (body == kGround) {
      expected(body_node, "payload.body", "a moving body (the payload cannot sit on the ground)");
    }
    d.payload.body = body;
    if (const toml::node* n = t->get("position")) {
      d.payload.position = vector<3>(*n, "payload.position", "m");
    }
    if (const toml::node* n = t->get("inertia_per_kg")) {
      d.payload.inertia_per_kg = inertia(*n, "payload.inertia_per_kg", true, "m^2");
    }
  }
  d.end_effector = d.payload.body;
  return d;
}

}  // namespace

RobotDescription parse_robot_toml(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& error) {
    const auto& where = error.source().begin;
    throw RobotFileError(source + ":" + std::to_string(where.line) + ":" +
                         std::to_string(where.column) +
                         ": TOML syntax error: " + std::string(error.description()));
  }
  Parser parser(source);
  RobotDescription description = parser.parse(root);
  description.toml = text;
  return description;
}

RobotDescription read_robot_file(const std::string& path) {
  std::string text;
  try {
    text = read_text_file(path, "robot file", kMaxConfigFileBytes);
  } catch (const std::invalid_argument& error) {
    throw RobotFileError(error.what());
  }
  return parse_robot_toml(text, path);
}

Robot load_robot(const std::string& name_or_path) {
  const auto names = builtin_robot_names();
  if (std::find(names.begin(), names.end(), name_or_path) != names.end()) {
    return Robot(parse_robot_toml(builtin_robot_toml(name_or_path),
                                  "built-in robot '" + name_or_path + "'"));
  }
  std::error_code ec;
  if (!std::filesystem::exists(name_or_path, ec)) {
    throw RobotFileError("load_robot fails: " + in_quotes(name_or_path) +
                         " is neither a built-in robot (" + list(names) +
                         ") nor an existing robot file");
  }
  return Robot(read_robot_file(name_or_path));
}

}  // namespace cablerobot
