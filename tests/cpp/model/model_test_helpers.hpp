// Shared helpers of the model tests: independent reference computations (written from the
// maths in docs/model.md, not from the library's code) and random poses.
#pragma once

#include <Eigen/Geometry>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/robot_file.hpp"

namespace cablerobot::testing {

/// R = Rz(phi) Ry(theta) Rx(psi) from Eigen's angle-axis products.
inline Eigen::Matrix3d reference_rotation(const Eigen::Vector3d& a) {
  return (Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(a.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

/// World position of a waypoint at pose X, from the description.
inline Eigen::Vector3d reference_point(const Waypoint& w, const Eigen::VectorXd& X) {
  if (w.body == kGround) return w.position;
  return X.segment<3>(6 * w.body) + reference_rotation(X.segment<3>(6 * w.body + 3)) * w.position;
}

/// Cable lengths from the description alone.
inline Eigen::VectorXd reference_lengths(const Robot& robot, const Eigen::VectorXd& X) {
  const auto& cables = robot.description().cables;
  Eigen::VectorXd l = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(cables.size()));
  for (std::size_t k = 0; k < cables.size(); ++k) {
    for (std::size_t i = 0; i + 1 < cables[k].route.size(); ++i) {
      l[k] += (reference_point(cables[k].route[i + 1], X) - reference_point(cables[k].route[i], X))
                  .norm();
    }
  }
  return l;
}

/// A pose near home: positions within +-pos, angles within +-ang.
inline Eigen::VectorXd random_pose(const Robot& robot, std::mt19937& rng, double pos = 0.02,
                                   double ang = 0.3) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd X = robot.home();
  for (int b = 0; b < robot.num_bodies(); ++b) {
    for (int i = 0; i < 3; ++i) X[6 * b + i] += pos * u(rng);
    for (int i = 3; i < 6; ++i) X[6 * b + i] += ang * u(rng);
  }
  return X;
}

inline Eigen::VectorXd random_vector(Eigen::Index n, std::mt19937& rng, double scale = 1.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd v(n);
  for (Eigen::Index i = 0; i < n; ++i) v[i] = scale * u(rng);
  return v;
}

/// (f(x + e u_i) - f(x - e u_i)) / 2e, u_i the i-th unit vector: the central difference of f at
/// x in coordinate i.
template <class F>
auto central_difference(const F& f, const Eigen::VectorXd& x, Eigen::Index i, double e) {
  Eigen::VectorXd xp = x, xm = x;
  xp(i) += e;
  xm(i) -= e;
  const std::decay_t<decltype(f(x))> d = (f(xp) - f(xm)) / (2 * e);
  return d;
}

/// (f(x + e v) - f(x - e v)) / 2e: the central difference of f at x along v.
template <class F>
auto central_difference_along(const F& f, const Eigen::VectorXd& x, const Eigen::VectorXd& v,
                              double e) {
  const Eigen::VectorXd xp = x + e * v, xm = x - e * v;
  const std::decay_t<decltype(f(x))> d = (f(xp) - f(xm)) / (2 * e);
  return d;
}

/// A two-body robot with routes that visit both bodies several times (for the Jacobian
/// tests of general routing), built from TOML text.
inline const char* kTwistedRobotToml = R"(
name = "twisted"
[[bodies]]
name = "U"
mass = 0.4
inertia = [[0.003, 0.0004, -0.0002], [0.0004, 0.002, 0.0001], [-0.0002, 0.0001, 0.004]]
home = [0.05, -0.02, -0.25, 0.1, -0.2, 0.3]
[[bodies]]
name = "V"
mass = 0.8
inertia = [0.002, 0.003, 0.004]
home = [-0.03, 0.04, -0.5, -0.15, 0.1, -0.4]
[[rings]]
body = "ground"
prefix = "G"
count = 4
radius = 0.7
[[points]]
name = "U1"
body = "U"
position = [0.05, 0.02, 0.01]
[[points]]
name = "U2"
body = "U"
position = [-0.04, 0.03, -0.02]
[[points]]
name = "V1"
body = "V"
position = [0.06, -0.01, 0.03]
[[points]]
name = "V2"
body = "V"
position = [-0.02, -0.05, 0.0]
[motor]
drum_radius = 0.02
rotor_inertia = 0.001
damping = 0.02
stall_torque = 0.5
free_speed = 40.0
[[cables]]
name = "a"
route = ["G1", "U1"]
[[cables]]
name = "b"
route = ["G2", "U2", "V1"]
[[cables]]
name = "c"
route = ["G3", "V2", "U1", "V1"]
[[cables]]
name = "d"
route = ["G4", "U2", "G1", "V2"]
[cables.motor]
drum_radius = 0.01
)";

/// `count` [[cables]] entries: cable `<name_prefix>k` from the point `<anchor_prefix>k` to the
/// point `to`, k = 1..count.
inline std::string cables_to_point_toml(int count, const std::string& name_prefix,
                                        const std::string& anchor_prefix, const std::string& to) {
  std::string text;
  for (int k = 1; k <= count; ++k) {
    text += "[[cables]]\nname = \"" + name_prefix + std::to_string(k) + "\"\nroute = [\"" +
            anchor_prefix + std::to_string(k) + "\", \"" + to + "\"]\n";
  }
  return text;
}

/// Body "C" (1 kg, home 0.4 m below the ground frame) under a ground ring of `anchors` points
/// A1..An of radius 0.6 m: the start of the one-body test robots.
inline std::string body_under_ring_toml(int anchors) {
  return R"(
[[bodies]]
name = "C"
mass = 1.0
inertia = [0.002, 0.002, 0.003]
home = [0.0, 0.0, -0.4, 0.0, 0.0, 0.0]
[[rings]]
body = "ground"
prefix = "A"
count = )" +
         std::to_string(anchors) + "\nradius = 0.6\n";
}

/// The motor of the one-body test robots.
inline const char* kSmallMotorToml = R"([motor]
drum_radius = 0.015
rotor_inertia = 0.0008
damping = 0.01
stall_torque = 0.3
free_speed = 30.0
)";

/// One body on eight cables (more cables than coordinates), T_min = 2 N.
inline std::string eight_cable_robot_toml() {
  std::string text = "\nname = \"eight\"" + body_under_ring_toml(4) + R"([[rings]]
body = "C"
prefix = "C"
count = 4
radius = 0.08
start_deg = 45.0
[[rings]]
body = "C"
prefix = "D"
count = 4
radius = 0.08
start_deg = 45.0
z = 0.05
)" + kSmallMotorToml +
                     R"([limits]
min_tension = 2.0
)";
  for (int k = 1; k <= 4; ++k) {
    text += "[[cables]]\nname = \"c" + std::to_string(k) + "\"\nroute = [\"A" + std::to_string(k) +
            "\", \"C" + std::to_string(k) + "\"]\n";
    text += "[[cables]]\nname = \"d" + std::to_string(k) + "\"\nroute = [\"A" + std::to_string(k) +
            "\", \"D" + std::to_string(k % 4 + 1) + "\"]\n";
  }
  return text;
}

/// `text` with a centre of mass `com` (a TOML array) added to every body (after its mass) and
/// the payload attached at `payload_position` on the last body with a distributed inertia.
inline std::string with_offset_centres_of_mass(std::string text,
                                               const std::vector<std::string>& coms,
                                               const std::string& payload_position) {
  std::size_t at = 0;
  for (const std::string& com : coms) {
    at = text.find("\nmass = ", at);
    at = text.find('\n', at + 1);
    text.insert(at + 1, "com = " + com + "\n");
  }
  text += "[payload]\nbody = \"" + std::string(coms.size() == 1 ? "C" : "V") +
          "\"\nposition = " + payload_position + "\ninertia_per_kg = [0.0004, 0.0005, 0.0006]\n";
  return text;
}

/// The two-body twisted robot with both centres of mass away from the body origins.
inline std::string twisted_offset_robot_toml() {
  return with_offset_centres_of_mass(
      kTwistedRobotToml, {"[0.03, -0.02, 0.05]", "[-0.04, 0.01, -0.06]"}, "[0.02, -0.03, -0.05]");
}

/// The eight-cable robot with its centre of mass 5 cm above and off its origin (as CoGiRo's).
inline std::string eight_offset_robot_toml() {
  return with_offset_centres_of_mass(eight_cable_robot_toml(), {"[0.01, -0.015, 0.05]"},
                                     "[0.0, 0.01, -0.03]");
}

}  // namespace cablerobot::testing
