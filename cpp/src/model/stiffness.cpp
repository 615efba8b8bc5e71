// The stiffness matrix of elastic cables and the natural modes (docs/elastic.md).
#include "cablerobot/model/stiffness.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "cablerobot/base/format.hpp"
#include "cablerobot/model/sagging_cable.hpp"

namespace cablerobot {
namespace {

using Eigen::Index;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kMinSegment = 1e-12;  // m, as the model: no direction below

// The k-th derivative (k = 0, 1, 2) of the elementary rotation about `axis` (0 x, 1 y, 2 z)
// by angle a: the 2 x 2 rotation block turned by a + k pi/2, the axis entry 1 for k = 0.
Matrix3d elementary(int axis, double a, int k) {
  const double c = std::cos(a + k * kPi / 2.0), s = std::sin(a + k * kPi / 2.0);
  Matrix3d r = Matrix3d::Zero();
  const int i = (axis + 1) % 3, j = (axis + 2) % 3;  // the plane the rotation turns
  r(i, i) = c;
  r(i, j) = -s;
  r(j, i) = s;
  r(j, j) = c;
  r(axis, axis) = k == 0 ? 1.0 : 0.0;
  return r;
}

// d^(o_psi + o_theta + o_phi) R / dpsi^o_psi dtheta^o_theta dphi^o_phi, R = Rz Ry Rx.
Matrix3d rotation_derivative(const Vector3d& a, int o_psi, int o_theta, int o_phi) {
  return elementary(2, a.z(), o_phi) * elementary(1, a.y(), o_theta) * elementary(0, a.x(), o_psi);
}

struct BodyRotations {
  Matrix3d R;
  Matrix3d dR[3];
  Matrix3d ddR[3][3];
};

BodyRotations body_rotations(const Vector3d& a) {
  BodyRotations b;
  b.R = rotation_derivative(a, 0, 0, 0);
  for (int i = 0; i < 3; ++i) {
    int o[3] = {0, 0, 0};
    o[i] = 1;
    b.dR[i] = rotation_derivative(a, o[0], o[1], o[2]);
    for (int j = 0; j < 3; ++j) {
      int q[3] = {0, 0, 0};
      q[i] += 1;
      q[j] += 1;
      b.ddR[i][j] = rotation_derivative(a, q[0], q[1], q[2]);
    }
  }
  return b;
}

void require_size(const char* function, const char* argument, Index got, Index expected) {
  if (got != expected) {
    throw std::invalid_argument(std::string(function) + " fails: " + argument + " has size " +
                                std::to_string(got) + ", expected " + std::to_string(expected));
  }
}

void require_finite(const char* function, const char* argument, const RefVec& v) {
  for (Index i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      throw std::invalid_argument(std::string(function) + " fails: " + argument + "[" +
                                  std::to_string(i) + "] is not finite (" + format_number(v[i]) +
                                  ")");
    }
  }
}

void check_arguments(const char* function, const Robot& robot, const RefVec& X, const RefVec& T,
                     const RefVec& EA, double payload) {
  const Index n = robot.num_coordinates(), m = robot.num_cables();
  require_size(function, "X", X.size(), n);
  require_finite(function, "X", X);
  require_size(function, "T", T.size(), m);
  require_finite(function, "T", T);
  require_size(function, "EA", EA.size(), m);
  const auto& cables = robot.description().cables;
  for (Index k = 0; k < m; ++k) {
    const std::string cable = "cable " + cables[static_cast<std::size_t>(k)].name;
    if (cables[static_cast<std::size_t>(k)].has_pulleys()) {
      // The length Hessians below are those of straight segments between waypoints: a
      // pulley's wrap is not in them, so the robot is refused rather than given a wrong matrix.
      throw std::invalid_argument(std::string(function) + " fails: " + cable +
                                  " runs over a pulley, which the stiffness model does not "
                                  "include yet (point waypoints only; docs/elastic.md)");
    }
    if (T[k] < 0.0) {
      throw std::invalid_argument(std::string(function) + " fails: T[" + std::to_string(k) + "] (" +
                                  cable + ") is " + format_number(T[k]) +
                                  " N, expected a tension >= 0 (a cable cannot push)");
    }
    if (!(std::isfinite(EA[k]) && EA[k] > 0.0)) {
      throw std::invalid_argument(
          std::string(function) + " fails: EA[" + std::to_string(k) + "] (" + cable + ") is " +
          format_number(EA[k]) +
          " N, expected a positive finite axial stiffness (a rigid cable, without `ea` in the "
          "robot file, has no finite stiffness: give it one)");
    }
  }
  if (!std::isfinite(payload) || payload < 0.0) {
    throw std::invalid_argument(std::string(function) +
                                " fails: payload must be a finite mass >= 0 kg, got " +
                                format_number(payload));
  }
}

// The catenaries of the cables with weight (model/sagging_cable.hpp): T are their winch-end
// tensions; with B the body point, J = dB/dX and f = -T_b t_b the end force, their part of
// K = -d(J^T f)/dX is J^T K3 J (into `elastic`: the span's stiffness, axial, sag and the
// turning of its plane) + T_b t_b . d2B/dX2 (into `geometric`: the body turning under a fixed
// end force); cable_stiffness is the chord's axial part u^T K3 u, unstretched_length L0.
void add_sagging_stiffness(const Robot& robot, const RefVec& X, const RefVec& T, const RefVec& EA,
                           StiffnessMatrices& s) {
  const RobotDescription& d = robot.description();
  const double g = d.gravity.norm();
  const Index n = robot.num_coordinates();
  for (std::size_t k = 0; k < d.cables.size(); ++k) {
    const Cable& cable = d.cables[k];
    if (!(g > 0.0 && cable.mass_per_length > 0.0)) continue;
    const Index kk = static_cast<Index>(k);
    const Waypoint& end = cable.route.back();
    const int b = end.body;
    const BodyRotations r = body_rotations(X.segment<3>(6 * b + 3));
    Eigen::Matrix<double, 3, Eigen::Dynamic> J =
        Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, n);
    J.block<3, 3>(0, 6 * b).setIdentity();
    for (int i = 0; i < 3; ++i) J.col(6 * b + 3 + i) = r.dR[i] * end.position;
    const Vector3d A = cable.route[cable.route.size() - 2].position;
    const Vector3d B = X.segment<3>(6 * b) + r.R * end.position;
    SaggingCable sc;
    try {
      sc = sagging_cable_from_tension(cable_span(A, B, d.gravity), T[kk], EA[kk],
                                      cable.mass_per_length * g);
    } catch (const std::exception& error) {
      throw CatenaryError("stiffness_matrices fails: cable " + cable.name + ": " + error.what());
    }
    s.elastic.noalias() += J.transpose() * sc.stiffness * J;
    for (int a = 0; a < 3; ++a) {
      for (int c = 0; c < 3; ++c) {
        s.geometric(6 * b + 3 + a, 6 * b + 3 + c) +=
            sc.T_end * sc.end_tangent.dot(r.ddR[a][c] * end.position);
      }
    }
    const Vector3d u = (B - A).normalized();
    s.cable_stiffness[kk] = u.dot(sc.stiffness * u);
    s.unstretched_length[kk] = sc.unstrained_length;
  }
}

}  // namespace

VectorXd cable_axial_stiffness(const Robot& robot) {
  const auto& cables = robot.description().cables;
  VectorXd ea(static_cast<Index>(cables.size()));
  for (std::size_t k = 0; k < cables.size(); ++k) {
    ea[static_cast<Index>(k)] = cables[k].axial_stiffness ? *cables[k].axial_stiffness
                                                          : std::numeric_limits<double>::infinity();
  }
  return ea;
}

VectorXd cable_axial_damping(const Robot& robot) {
  const auto& cables = robot.description().cables;
  VectorXd ca(static_cast<Index>(cables.size()));
  for (std::size_t k = 0; k < cables.size(); ++k) {
    ca[static_cast<Index>(k)] = cables[k].axial_stiffness ? cables[k].axial_damping : 0.0;
  }
  return ca;
}

std::vector<MatrixXd> cable_length_hessians(const Robot& robot, const RefVec& X) {
  const Index n = robot.num_coordinates();
  require_size("cable_length_hessians", "X", X.size(), n);
  require_finite("cable_length_hessians", "X", X);
  std::vector<BodyRotations> rot;
  for (int b = 0; b < robot.num_bodies(); ++b)
    rot.push_back(body_rotations(X.segment<3>(6 * b + 3)));
  const auto& cables = robot.description().cables;
  std::vector<MatrixXd> hessians;
  Eigen::Matrix<double, 3, Eigen::Dynamic> Ja(3, n), Jb(3, n);
  for (std::size_t k = 0; k < cables.size(); ++k) {
    MatrixXd H = MatrixXd::Zero(n, n);
    const auto& route = cables[k].route;
    auto point = [&](const Waypoint& w, Eigen::Matrix<double, 3, Eigen::Dynamic>& J) {
      J.setZero();
      if (w.body == kGround) return Vector3d(w.position);
      const int b = w.body;
      J.block<3, 3>(0, 6 * b).setIdentity();
      for (int i = 0; i < 3; ++i) J.col(6 * b + 3 + i) = rot[b].dR[i] * w.position;
      return Vector3d(X.segment<3>(6 * b) + rot[b].R * w.position);
    };
    for (std::size_t i = 0; i + 1 < route.size(); ++i) {
      const Vector3d pa = point(route[i], Ja);
      const Vector3d pb = point(route[i + 1], Jb);
      const Vector3d s = pb - pa;
      const double d = s.norm();
      if (!(d > kMinSegment)) {
        throw std::runtime_error("cable_length_hessians fails: cable " + cables[k].name +
                                 " has a zero-length segment " + route[i].label + "-" +
                                 route[i + 1].label);
      }
      const Vector3d u = s / d;
      const Eigen::Matrix<double, 3, Eigen::Dynamic> Js = Jb - Ja;
      H.noalias() += Js.transpose() * ((Matrix3d::Identity() - u * u.transpose()) / d) * Js;
      // u . d2 s / dX2: the rotations' second derivatives at either end.
      for (int end = 0; end < 2; ++end) {
        const Waypoint& w = end == 0 ? route[i] : route[i + 1];
        if (w.body == kGround) continue;
        const double sign = end == 0 ? -1.0 : 1.0;
        const int o = 6 * w.body + 3;
        for (int a = 0; a < 3; ++a) {
          for (int c = 0; c < 3; ++c) {
            H(o + a, o + c) += sign * u.dot(rot[w.body].ddR[a][c] * w.position);
          }
        }
      }
    }
    hessians.push_back(std::move(H));
  }
  return hessians;
}

StiffnessMatrices stiffness_matrices(const Robot& robot, const RefVec& X, const RefVec& T,
                                     const RefVec& EA, double payload) {
  check_arguments("stiffness_matrices", robot, X, T, EA, payload);
  const Index n = robot.num_coordinates(), m = robot.num_cables();
  StiffnessMatrices s;
  s.lengths = robot.cable_lengths(X);
  const MatrixXd L = robot.cable_jacobian(X);
  s.cable_stiffness = (EA + T).cwiseQuotient(s.lengths);
  s.unstretched_length = s.lengths.cwiseProduct(EA).cwiseQuotient(EA + T);
  // A cable with weight (docs/sag.md) contributes its catenary's stiffness instead, below.
  const RobotDescription& description = robot.description();
  const double g = description.gravity.norm();
  auto sagging = [&](Index k) {
    return g > 0.0 && description.cables[static_cast<std::size_t>(k)].mass_per_length > 0.0;
  };
  VectorXd straight_stiffness = s.cable_stiffness;
  for (Index k = 0; k < m; ++k) {
    if (sagging(k)) straight_stiffness[k] = 0.0;
  }
  s.elastic = L.transpose() * straight_stiffness.asDiagonal() * L;
  s.geometric = MatrixXd::Zero(n, n);
  const std::vector<MatrixXd> H = cable_length_hessians(robot, X);
  for (Index k = 0; k < m; ++k) {
    if (!sagging(k)) s.geometric += T[k] * H[static_cast<std::size_t>(k)];
  }
  add_sagging_stiffness(robot, X, T, EA, s);
  // Gravity: V = -g . sum m p_com, so dD/dX = -g . d2(R c)/dTheta2 (mass-weighted c).
  s.gravity = MatrixXd::Zero(n, n);
  const RobotDescription& d = robot.description();
  for (int b = 0; b < robot.num_bodies(); ++b) {
    Vector3d moment =
        d.bodies[static_cast<std::size_t>(b)].mass * d.bodies[static_cast<std::size_t>(b)].com;
    if (b == d.payload.body) moment += payload * d.payload.position;
    const BodyRotations r = body_rotations(X.segment<3>(6 * b + 3));
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        s.gravity(6 * b + 3 + i, 6 * b + 3 + j) = -d.gravity.dot(r.ddR[i][j] * moment);
      }
    }
  }
  s.total = s.elastic + s.geometric + s.gravity;
  return s;
}

NaturalModes natural_modes(const Robot& robot, const RefVec& X, const RefVec& T, const RefVec& EA,
                           double payload, MotorCoupling motors) {
  check_arguments("natural_modes", robot, X, T, EA, payload);
  const StiffnessMatrices s = stiffness_matrices(robot, X, T, EA, payload);
  const MatrixXd M = robot.mass_matrix(X, payload);
  const std::vector<int>& free = robot.free_coordinates();
  const Index nf = static_cast<Index>(free.size()), n = robot.num_coordinates();
  const Index m = robot.num_cables();
  const Index extra = motors == MotorCoupling::free ? m : 0;
  MatrixXd Kr = MatrixXd::Zero(nf + extra, nf + extra), Mr = MatrixXd::Zero(nf + extra, nf + extra);
  for (Index i = 0; i < nf; ++i) {
    for (Index j = 0; j < nf; ++j) {
      Kr(i, j) = s.total(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]);
      Mr(i, j) = M(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]);
    }
  }
  if (extra > 0) {
    const MatrixXd L = robot.cable_jacobian(X);
    const VectorXd& r = robot.drum_radii();
    for (Index k = 0; k < m; ++k) {
      const double kr = s.cable_stiffness[k] * r[k];
      for (Index i = 0; i < nf; ++i) {
        Kr(i, nf + k) = kr * L(k, free[static_cast<std::size_t>(i)]);
        Kr(nf + k, i) = Kr(i, nf + k);
      }
      Kr(nf + k, nf + k) = kr * r[k];
      const double j = robot.description().cables[static_cast<std::size_t>(k)].motor.rotor_inertia;
      if (!(j > 0.0)) {
        throw std::invalid_argument("natural_modes fails: the motor of cable " +
                                    robot.description().cables[static_cast<std::size_t>(k)].name +
                                    " has rotor_inertia " + format_number(j) +
                                    " kg m^2; free motors need a positive inertia");
      }
      Mr(nf + k, nf + k) = j;
    }
  }
  const MatrixXd Ks = 0.5 * (Kr + Kr.transpose());
  Eigen::GeneralizedSelfAdjointEigenSolver<MatrixXd> solver(Ks, Mr);
  if (solver.info() != Eigen::Success) {
    throw std::runtime_error(
        "natural_modes fails: the generalised eigenproblem K v = omega^2 M v has no solution "
        "(the mass matrix is not positive definite: gimbal lock?)");
  }
  NaturalModes out;
  out.motors = motors;
  out.eigenvalues = solver.eigenvalues();
  out.frequencies.resize(out.eigenvalues.size());
  for (Index i = 0; i < out.eigenvalues.size(); ++i) {
    const double l = out.eigenvalues[i];
    out.frequencies[i] = (l >= 0.0 ? 1.0 : -1.0) * std::sqrt(std::abs(l)) / (2.0 * kPi);
  }
  const MatrixXd& V = solver.eigenvectors();
  out.shapes = MatrixXd::Zero(n + extra, nf + extra);
  for (Index i = 0; i < nf; ++i) out.shapes.row(free[static_cast<std::size_t>(i)]) = V.row(i);
  for (Index k = 0; k < extra; ++k) out.shapes.row(n + k) = V.row(nf + k);
  return out;
}

}  // namespace cablerobot
