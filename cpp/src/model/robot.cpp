// Kinematics and dynamics of a multi-stage cable robot (docs/model.md and 3).
#include "cablerobot/model/robot.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "cablerobot/base/format.hpp"
#include "cablerobot/model/euler_angles.hpp"

namespace cablerobot {
namespace {

using Eigen::Index;
using Eigen::Matrix3d;
using Eigen::Vector3d;

// Segments shorter than this have no usable direction.
constexpr double kMinSegmentLength = 1e-12;  // m
// |cos(theta)| below this is (too near) gimbal lock: det P = cos(theta), and the rotational
// mass matrix P^T I P has a condition number of about 1/cos^2(theta) (times that of I), so
// at 1e-5 it is 1e10 and M^-1 keeps at most 6 of 16 digits; closer, results are finite but
// wrong (1e-9 from pi/2 a forward-of-inverse round trip was off by 12 for 0.1).
constexpr double kGimbalLockCos = 1e-5;
constexpr double kMaxRotationalCondition = 1.0 / (kGimbalLockCos * kGimbalLockCos);
// Inverse dynamics refuses a cable Jacobian whose estimated condition number exceeds this:
// the tensions would carry no correct digit.
constexpr double kMaxJacobianCondition = 1e12;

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

void require_vector(const char* function, const char* argument, const RefVec& v, Index expected) {
  require_size(function, argument, v.size(), expected);
  require_finite(function, argument, v);
}

void require_payload(const char* function, double payload) {
  if (!std::isfinite(payload) || payload < 0.0) {
    throw std::invalid_argument(std::string(function) +
                                " fails: payload must be a finite mass >= 0 kg, got " +
                                format_number(payload));
  }
}

// ---- validation of a description -------------------------------------------------------

[[noreturn]] void description_error(const RobotDescription& d, const std::string& field,
                                    const std::string& what) {
  throw std::invalid_argument("Robot fails: " + (d.source.empty() ? d.name : d.source) + ": " +
                              field + ": " + what);
}

bool finite3(const Vector3d& v) { return v.allFinite(); }

// Empty string when `inertia` is a physical inertia tensor (symmetric positive definite,
// principal moments obeying the triangle inequality); `allow_zero` accepts semi-definite.
std::string inertia_problem(const Matrix3d& inertia, bool allow_zero) {
  if (!inertia.allFinite()) return "has a non-finite entry";
  const double scale = inertia.cwiseAbs().maxCoeff();
  if ((inertia - inertia.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale) {
    return "is not symmetric";
  }
  if (scale == 0.0) return allow_zero ? "" : "is zero (expected positive definite)";
  Eigen::SelfAdjointEigenSolver<Matrix3d> eig(0.5 * (inertia + inertia.transpose()),
                                              Eigen::EigenvaluesOnly);
  const Vector3d moments = eig.eigenvalues();
  if (allow_zero ? moments.minCoeff() < -1e-12 * scale : moments.minCoeff() <= 0.0) {
    return std::string("is not positive ") + (allow_zero ? "semi-" : "") +
           "definite (principal moments " + format_number(moments[0]) + ", " +
           format_number(moments[1]) + ", " + format_number(moments[2]) + ")";
  }
  const double slack = 1e-9 * moments.sum();
  for (int i = 0; i < 3; ++i) {
    if (moments[i] > moments[(i + 1) % 3] + moments[(i + 2) % 3] + slack) {
      return "has principal moments " + format_number(moments[0]) + ", " +
             format_number(moments[1]) + ", " + format_number(moments[2]) +
             " that break the triangle inequality (no rigid body has them)";
    }
  }
  return "";
}

void validate(const RobotDescription& d) {
  if (d.bodies.empty()) description_error(d, "bodies", "expected at least one moving body");
  const int nb = static_cast<int>(d.bodies.size());
  for (int b = 0; b < nb; ++b) {
    const Body& body = d.bodies[b];
    const std::string field = "bodies[" + std::to_string(b) + "]";
    if (!(std::isfinite(body.mass) && body.mass > 0.0)) {
      description_error(d, field + ".mass",
                        "expected a positive mass, got " + format_number(body.mass));
    }
    const std::string problem = inertia_problem(body.inertia, false);
    if (!problem.empty()) description_error(d, field + ".inertia", "the inertia " + problem);
    if (!body.home.allFinite()) description_error(d, field + ".home", "has a non-finite entry");
    if (!body.com.allFinite()) description_error(d, field + ".com", "has a non-finite entry");
    if (std::abs(std::cos(body.home[4])) < 1e-6) {
      description_error(d, field + ".home[4]", "theta at gimbal lock (cos(theta) = 0)");
    }
  }
  for (std::size_t k = 0; k < d.cables.size(); ++k) {
    const Cable& cable = d.cables[k];
    const std::string field = "cables[" + std::to_string(k) + "]";
    if (cable.route.size() < 2) {
      description_error(
          d, field + ".route",
          "expected at least two waypoints, got " + std::to_string(cable.route.size()));
    }
    if (cable.route.front().body != kGround) {
      description_error(d, field + ".route[0]", "expected the first waypoint on the ground");
    }
    bool touches_body = false;
    for (std::size_t i = 0; i < cable.route.size(); ++i) {
      const Waypoint& w = cable.route[i];
      if (w.body != kGround && (w.body < 0 || w.body >= nb)) {
        description_error(d, field + ".route[" + std::to_string(i) + "]",
                          "body index " + std::to_string(w.body) + " out of range");
      }
      if (!finite3(w.position)) {
        description_error(d, field + ".route[" + std::to_string(i) + "]", "non-finite position");
      }
      touches_body = touches_body || w.body != kGround;
    }
    if (!touches_body) {
      description_error(d, field + ".route", "touches no moving body");
    }
    if (cable.pulley) {
      if (!(std::isfinite(cable.pulley->radius) && cable.pulley->radius >= 0.0)) {
        description_error(d, field + ".pulley.radius",
                          "expected a radius >= 0 m, got " + format_number(cable.pulley->radius));
      }
      if (!(finite3(cable.pulley->axis) && cable.pulley->axis.stableNorm() > 0.0)) {
        description_error(d, field + ".pulley.axis", "expected a finite non-zero vector");
      }
    }
    int previous_pulley = cable.pulley ? 0 : -2;
    for (std::size_t j = 0; j < cable.route_pulleys.size(); ++j) {
      const RoutePulley& rp = cable.route_pulleys[j];
      const std::string rfield = field + ".route_pulleys[" + std::to_string(j) + "]";
      const int last = static_cast<int>(cable.route.size()) - 2;
      if (!(rp.waypoint >= 1 && rp.waypoint <= last)) {
        description_error(d, rfield + ".waypoint",
                          "expected an inner waypoint 1 .. " + std::to_string(last) + ", got " +
                              std::to_string(rp.waypoint));
      }
      if (!(rp.waypoint > previous_pulley + 1)) {
        description_error(d, rfield + ".waypoint",
                          "expected the pulleys in route order with a point between two "
                          "pulleys (their neighbours must be points), got waypoint " +
                              std::to_string(rp.waypoint) + " after a pulley at " +
                              std::to_string(previous_pulley));
      }
      if (!(std::isfinite(rp.radius) && rp.radius >= 0.0)) {
        description_error(d, rfield + ".radius",
                          "expected a radius >= 0 m, got " + format_number(rp.radius));
      }
      previous_pulley = rp.waypoint;
    }
    const Motor& motor = cable.motor;
    if (!(std::isfinite(motor.drum_radius) && motor.drum_radius > 0.0)) {
      description_error(d, field + ".motor.drum_radius", "expected a positive radius");
    }
    if (!(std::isfinite(motor.rotor_inertia) && motor.rotor_inertia >= 0.0)) {
      description_error(d, field + ".motor.rotor_inertia", "expected a value >= 0");
    }
    if (!(std::isfinite(motor.damping) && motor.damping >= 0.0)) {
      description_error(d, field + ".motor.damping", "expected a value >= 0");
    }
    if (!(std::isfinite(motor.stall_torque) && motor.stall_torque > 0.0)) {
      description_error(d, field + ".motor.stall_torque", "expected a positive torque");
    }
    if (!(std::isfinite(motor.free_speed) && motor.free_speed > 0.0)) {
      description_error(d, field + ".motor.free_speed", "expected a positive speed");
    }
  }
  if (!finite3(d.gravity)) description_error(d, "gravity", "has a non-finite entry");
  const Limits& lim = d.limits;
  if (!(std::isfinite(lim.min_tension) && lim.min_tension >= 0.0)) {
    description_error(d, "limits.min_tension", "expected a tension >= 0");
  }
  if (!(std::isfinite(lim.min_cable_distance) && lim.min_cable_distance >= 0.0)) {
    description_error(d, "limits.min_cable_distance", "expected a distance >= 0");
  }
  if (!(std::isfinite(lim.max_tracking_error) && lim.max_tracking_error > 0.0)) {
    description_error(d, "limits.max_tracking_error", "expected a positive distance");
  }
  if (d.payload.body < 0 || d.payload.body >= nb) {
    description_error(d, "payload.body",
                      "body index " + std::to_string(d.payload.body) + " out of range");
  }
  if (!d.payload.position.allFinite()) {
    description_error(d, "payload.position", "has a non-finite entry");
  }
  const std::string problem = inertia_problem(d.payload.inertia_per_kg, true);
  if (!problem.empty()) {
    description_error(d, "payload.inertia_per_kg", "the inertia per kg " + problem);
  }
  if (d.end_effector < 0 || d.end_effector >= nb) {
    description_error(d, "end_effector",
                      "body index " + std::to_string(d.end_effector) + " out of range");
  }
  validate_cable_weight(d);
}

// Estimated 1-norm condition number of the upper triangular n x n matrix `r` (Hager's
// estimator of ||r^-1||_1, as in LAPACK's xLACON); x, y, z are scratch vectors of size n.
template <typename Triangle>
double triangular_condition_estimate(const Triangle& r, VectorXd& x, VectorXd& y, VectorXd& z) {
  const Index n = r.rows();
  if (n == 0) return 1.0;
  double norm = 0.0;
  for (Index j = 0; j < n; ++j) {
    if (r(j, j) == 0.0) return std::numeric_limits<double>::infinity();
    norm = std::max(norm, r.col(j).head(j + 1).cwiseAbs().sum());
  }
  const auto upper = r.template triangularView<Eigen::Upper>();
  double inverse_norm = 0.0;
  x.setConstant(1.0 / static_cast<double>(n));
  for (int iteration = 0; iteration < 5; ++iteration) {
    y = x;
    upper.solveInPlace(y);
    inverse_norm = y.cwiseAbs().sum();
    for (Index i = 0; i < n; ++i) z[i] = y[i] >= 0.0 ? 1.0 : -1.0;
    upper.transpose().solveInPlace(z);
    Index j = 0;
    const double z_max = z.cwiseAbs().maxCoeff(&j);
    if (iteration > 0 && z_max <= z.dot(x)) break;
    x.setZero();
    x[j] = 1.0;
  }
  // Higham's extra test vector guards against the estimator's rare underestimates.
  for (Index i = 0; i < n; ++i) {
    const double sign = (i % 2 == 0) ? 1.0 : -1.0;
    y[i] = sign * (1.0 + (n > 1 ? static_cast<double>(i) / static_cast<double>(n - 1) : 0.0));
  }
  upper.solveInPlace(y);
  inverse_norm = std::max(inverse_norm, 2.0 * y.cwiseAbs().sum() / (3.0 * static_cast<double>(n)));
  return norm * inverse_norm;
}

// x <- Q x (or Q^T x) with Q = H_0 H_1 ... H_{k-1} the Householder factor of a QR
// decomposition in Eigen's storage: H_i = I - tau_i v_i v_i^T, v_i = [0..0, 1, qr(i+1:, i)].
// (Eigen's HouseholderSequence allocates a temporary per reflector when applied to a vector.)
void apply_householder_q(const MatrixXd& qr, const VectorXd& tau, OutVec x, bool transpose) {
  const Index count = tau.size();
  for (Index step = 0; step < count; ++step) {
    const Index i = transpose ? step : count - 1 - step;
    const Index tail = x.size() - i - 1;
    const double s = tau[i] * (x[i] + qr.col(i).tail(tail).dot(x.tail(tail)));
    x[i] -= s;
    x.tail(tail) -= s * qr.col(i).tail(tail);
  }
}

// Forward dynamics needs M^-1: refuse an evaluation taken at gimbal lock, naming the body.
void require_no_gimbal_lock(const char* fn, const RobotDescription& description,
                            const ModelEvaluation& ev) {
  if (ev.gimbal_lock_body < 0) return;
  const double c = std::abs(std::cos(ev.X[6 * ev.gimbal_lock_body + 4]));
  throw std::runtime_error(
      std::string(fn) + " fails: body '" + description.bodies[ev.gimbal_lock_body].name +
      "' is too near gimbal lock (cos(theta) = " + format_number(c) +
      "): the mass matrix in roll-pitch-yaw coordinates has a condition "
      "number of about 1/cos^2(theta) = " +
      format_number(c > 0.0 ? 1.0 / (c * c) : std::numeric_limits<double>::infinity()) +
      ", limit " + format_number(kMaxRotationalCondition) + ", so the result would be meaningless");
}

// Finite inputs can still overflow (tau = 1e308): never return what is not finite.
void require_finite_result(const char* fn, const char* what, const Eigen::Ref<const VectorXd>& v) {
  if (v.allFinite()) return;
  throw std::runtime_error(std::string(fn) + " fails: the " + what +
                           " are not finite (the inputs are too large for the model: an "
                           "overflow)");
}

// The motor kinematics of cable k, the one place they are written: the drum turns as the
// cable pays out, beta' = -(L_k X') / r and beta'' = d/dt beta' = -(L_k X'' + L'_k X') / r.
double motor_speed(const ModelEvaluation& ev, int k, double r) {
  return -ev.L.row(k).dot(ev.Xd) / r;
}

double motor_acceleration(const ModelEvaluation& ev, const Eigen::Ref<const VectorXd>& Xdd, int k,
                          double r) {
  return -(ev.L.row(k).dot(Xdd) + ev.Ldot.row(k).dot(ev.Xd)) / r;
}

// The allocating form of a function on an evaluated workspace: checks X and X', evaluates the
// model at (X, X', payload) and lets `compute(ev, out)` fill a fresh vector of `size`.
template <class Compute>
VectorXd on_evaluation(const Robot& robot, const char* function, const RefVec& X, const RefVec& Xd,
                       double payload, int size, Compute&& compute) {
  require_vector(function, "X", X, robot.num_coordinates());
  require_vector(function, "Xd", Xd, robot.num_coordinates());
  ModelEvaluation ev = robot.make_workspace();
  robot.evaluate(X, Xd, payload, ev);
  VectorXd out(size);
  compute(ev, out);
  return out;
}

}  // namespace

// ---- construction ----------------------------------------------------------------------

Robot::Robot(RobotDescription description) : description_(std::move(description)) {
  validate(description_);
  const int m = num_cables();
  cable_offsets_.reserve(m + 1);
  cable_offsets_.push_back(0);
  drum_radius_.resize(m);
  rotor_inertia_.resize(m);
  damping_.resize(m);
  for (int k = 0; k < m; ++k) {
    const Cable& cable = description_.cables[k];
    for (const Waypoint& w : cable.route) points_.push_back({w.body, w.position});
    route_radius_.resize(points_.size(), 0.0);
    for (const RoutePulley& rp : cable.route_pulleys) {
      route_radius_[cable_offsets_.back() + rp.waypoint] = rp.radius;  // 0: the point model
    }
    cable_offsets_.push_back(static_cast<int>(points_.size()));
    pulleys_.emplace_back();
    if (cable.pulley) {
      // The kernel's entry tangent is the axis (the cable runs in along it); its reference
      // direction (the zero of the swivel angle, which no length depends on) is the unit
      // vector normal to the axis nearest to the world axis least aligned with it.
      const Vector3d a = cable.pulley->axis.stableNormalized();
      Index least = 0;
      a.cwiseAbs().minCoeff(&least);
      const Vector3d e = Vector3d::Unit(least);
      pulleys_.back().emplace(cable.route.front().position, a, a, (e - e.dot(a) * a).normalized(),
                              cable.pulley->radius);
    }
    drum_radius_[k] = cable.motor.drum_radius;
    rotor_inertia_[k] = cable.motor.rotor_inertia;
    damping_[k] = cable.motor.damping;
  }
  inertia_weight_ = rotor_inertia_.array() / drum_radius_.array().square();
  damping_weight_ = damping_.array() / drum_radius_.array().square();
  // Tension bounds in force (one definition: docs/tension-distribution.md).
  tension_lower_.resize(m);
  tension_upper_.resize(m);
  for (int k = 0; k < m; ++k) {
    const Cable& cable = description_.cables[k];
    tension_lower_[k] = cable.min_tension.value_or(description_.limits.min_tension);
    tension_upper_[k] = cable.max_tension.value_or(description_.limits.max_tension.value_or(
        cable.motor.stall_torque / cable.motor.drum_radius));
    if (!(tension_lower_[k] <= tension_upper_[k])) {
      description_error(description_, "cables[" + std::to_string(k) + "]",
                        "expected T_min <= T_max, got T_min = " + format_number(tension_lower_[k]) +
                            " N > T_max = " + format_number(tension_upper_[k]) + " N");
    }
  }
  for (int b = 0; b < num_bodies(); ++b) {
    for (int i = 0; i < 6; ++i) {
      if (description_.bodies[b].dofs[i]) free_coordinates_.push_back(6 * b + i);
    }
  }
  if (free_coordinates_.empty())
    description_error(description_, "bodies", "no body has a free coordinate (dofs)");
  tension_reference_ = tension_lower_.array() + 1.0;
  tension_weights_ = VectorXd::Ones(m);
}

VectorXd Robot::home() const {
  VectorXd x(num_coordinates());
  for (int b = 0; b < num_bodies(); ++b) x.segment<6>(6 * b) = description_.bodies[b].home;
  return x;
}

ModelEvaluation Robot::make_workspace() const {
  const Index n = num_coordinates(), m = num_cables();
  const std::size_t points = points_.size();
  ModelEvaluation ev;
  ev.X = VectorXd::Zero(n);
  ev.Xd = VectorXd::Zero(n);
  ev.lengths = VectorXd::Zero(m);
  ev.L = MatrixXd::Zero(m, n);
  ev.Ldot = MatrixXd::Zero(m, n);
  ev.M = MatrixXd::Zero(n, n);
  ev.h = VectorXd::Zero(n);
  ev.D = VectorXd::Zero(n);
  ev.Mt = MatrixXd::Zero(n, n);
  ev.Nt = MatrixXd::Zero(n, n);
  ev.coriolis = MatrixXd::Zero(n, n);
  ev.Mt_llt = Eigen::LLT<MatrixXd>(n);
  ev.bodies.assign(num_bodies(), BodyKinematics());
  ev.points.assign(points, Vector3d::Zero());
  ev.point_velocities.assign(points, Vector3d::Zero());
  ev.scratch_nm = MatrixXd::Zero(n, m);
  ev.scratch_mn = MatrixXd::Zero(m, n);
  ev.scratch_n = VectorXd::Zero(n);
  ev.scratch_m = VectorXd::Zero(m);
  ev.scratch_n2 = VectorXd::Zero(n);
  ev.scratch_n3 = VectorXd::Zero(n);
  ev.scratch_n4 = VectorXd::Zero(n);
  const Index nf = num_free_coordinates();
  ev.jacobian_qr = Eigen::ColPivHouseholderQR<MatrixXd>(m, nf);
  if (m >= nf) ev.tension_solver = TensionDistributor(static_cast<int>(m), static_cast<int>(nf));
  ev.L_free = MatrixXd::Zero(m, nf);
  ev.wrench_free = VectorXd::Zero(nf);
  ev.scratch_f2 = VectorXd::Zero(nf);
  ev.scratch_f3 = VectorXd::Zero(nf);
  ev.scratch_f4 = VectorXd::Zero(nf);
  if (has_cable_weight(description_)) ev.sag.resize(static_cast<int>(m), static_cast<int>(n));
  return ev;
}

void Robot::check_workspace(const char* function, const ModelEvaluation& ev) const {
  if (ev.L.rows() != num_cables() || ev.L.cols() != num_coordinates() ||
      ev.bodies.size() != description_.bodies.size() || ev.points.size() != points_.size()) {
    throw std::invalid_argument(std::string(function) +
                                " fails: the workspace was not made for this robot (use "
                                "Robot::make_workspace() of the same robot)");
  }
}

// ---- kinematics ------------------------------------------------------------------------

PulleyKinematics Robot::pulley_segment(const char* function, int k, const Vector3d& next,
                                       const RefVec& X) const {
  try {
    return pulleys_[k]->evaluate(next);
  } catch (const PulleyPoseError& error) {
    const Cable& cable = description_.cables[k];
    std::string pose;
    for (Index i = 0; i < X.size(); ++i) pose += (i ? ", " : "") + format_number(X[i]);
    throw PulleyPoseError(std::string(function) + " fails: cable '" + cable.name +
                          "' over its pulley at " +
                          (cable.route[0].label.empty() ? "waypoint 0" : cable.route[0].label) +
                          " (radius " + format_number(cable.pulley->radius) +
                          " m) has no solution at X = [" + pose + "]: " + error.what());
  }
}

RoutePulleyKinematics Robot::route_segment(const char* function, int k, int i,
                                           const ModelEvaluation& ev, const RefVec& X) const {
  try {
    return route_pulley(ev.points[i - 1], ev.points[i], ev.points[i + 1],
                        ev.point_velocities[i - 1], ev.point_velocities[i],
                        ev.point_velocities[i + 1], route_radius_[i]);
  } catch (const PulleyPoseError& error) {
    const Cable& cable = description_.cables[k];
    const int w = i - cable_offsets_[k];
    std::string pose;
    for (Index j = 0; j < X.size(); ++j) pose += (j ? ", " : "") + format_number(X[j]);
    throw PulleyPoseError(
        std::string(function) + " fails: cable '" + cable.name + "' over its pulley at " +
        (cable.route[w].label.empty() ? "waypoint " + std::to_string(w) : cable.route[w].label) +
        " (radius " + format_number(route_radius_[i]) + " m) has no solution at X = [" + pose +
        "]: " + error.what());
  }
}

void Robot::compute_points(const RefVec& X, const RefVec& Xd, ModelEvaluation& ev) const {
  for (int b = 0; b < num_bodies(); ++b) {
    BodyKinematics& body = ev.bodies[b];
    const Vector3d angles = X.segment<3>(6 * b + 3);
    const Vector3d rates = Xd.segment<3>(6 * b + 3);
    body.R = rotation_matrix(angles);
    body.P = angular_velocity_matrix(angles);
    body.Pdot = angular_velocity_matrix_rate(angles, rates);
    body.omega = body.P * rates;
  }
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const PointRef& point = points_[i];
    if (point.body == kGround) {
      ev.points[i] = point.position;
      ev.point_velocities[i].setZero();
      continue;
    }
    const BodyKinematics& body = ev.bodies[point.body];
    ev.points[i] = X.segment<3>(6 * point.body) + body.R * point.position;
    ev.point_velocities[i] =
        Xd.segment<3>(6 * point.body) + body.R * body.omega.cross(point.position);
  }
}

void Robot::evaluate(const RefVec& X, const RefVec& Xd, double payload,
                     ModelEvaluation& out) const {
  const Index n = num_coordinates();
  require_vector("evaluate", "X", X, n);
  require_vector("evaluate", "Xd", Xd, n);
  require_payload("evaluate", payload);
  check_workspace("evaluate", out);
  out.X = X;
  out.Xd = Xd;
  out.payload = payload;
  compute_points(X, Xd, out);

  // Cables: each segment a -> b adds u^T (J_b - J_a) to the cable's row of L, with
  // u the unit vector from a to b, and d/dt of that to L' (u' = (I - u u^T)(x_b' - x_a')/s).
  out.L.setZero();
  out.Ldot.setZero();
  for (int k = 0; k < num_cables(); ++k) {
    double length = 0.0;
    RoutePulleyKinematics route;  // the pulley at an inner waypoint i + 1, then i
    for (int i = cable_offsets_[k]; i + 1 < cable_offsets_[k + 1]; ++i) {
      const Vector3d dv = out.point_velocities[i + 1] - out.point_velocities[i];
      Vector3d u, ud;
      if (route_radius_[i + 1] > 0.0) {
        // Into a pulley at an inner waypoint: the free part to its in point, with the body
        // terms of the point model (the force acts through the centre; route_pulley.hpp).
        route = route_segment("evaluate", k, i + 1, out, X);
        length += route.in_length;
        u = route.in_direction;
        ud = route.in_direction_rate;
      } else if (route_radius_[i] > 0.0) {  // out of it: the wrap and the free part out
        length += route_radius_[i] * route.wrap + route.out_length;
        u = route.out_direction;
        ud = route.out_direction_rate;
      } else if (i == cable_offsets_[k] && pulleys_[k]) {
        // Over the pulley: l = r_p beta + f, dl/dp = e (the free direction from the leave
        // point) and d/dt e = (de/dp) p' (A on the ground, so dv = p').
        const PulleyKinematics pk = pulley_segment("evaluate", k, out.points[i + 1], X);
        length += pk.length;
        u = pk.direction;
        ud.noalias() = pk.ddirection_dp * dv;
      } else {
        const Vector3d d = out.points[i + 1] - out.points[i];
        const double s = d.norm();
        if (!(s > kMinSegmentLength)) {
          const Cable& cable = description_.cables[k];
          const int segment = i - cable_offsets_[k];
          auto label = [&](int w) {
            return cable.route[w].label.empty() ? "waypoint " + std::to_string(w)
                                                : cable.route[w].label;
          };
          throw std::runtime_error("evaluate fails: segment " + std::to_string(segment) +
                                   " of cable '" + cable.name + "' (" + label(segment) + " -> " +
                                   label(segment + 1) +
                                   ") has zero length at this pose, so its direction is undefined");
        }
        length += s;
        u = d / s;
        ud = (dv - u * u.dot(dv)) / s;
      }
      for (int end = 0; end < 2; ++end) {
        const int p = i + end;
        const int body = points_[p].body;
        if (body == kGround) continue;
        // With J = dx/dTheta = -R [r]x P and J' = -R [omega]x [r]x P - R [r]x P', in body-frame
        // vectors v = R^T u, vd = R^T u':  u^T J = (P^T (r x v))^T,
        // u'^T J = (P^T (r x vd))^T,  u^T J' = (P^T ((omega x v) x r) + P'^T (r x v))^T.
        const double sign = end == 1 ? 1.0 : -1.0;
        const BodyKinematics& kin = out.bodies[body];
        const Vector3d& r = points_[p].position;
        const Vector3d v = kin.R.transpose() * u;
        const Vector3d vd = kin.R.transpose() * ud;
        const Vector3d r_cross_v = r.cross(v);
        out.L.row(k).segment<3>(6 * body) += sign * u.transpose();
        out.L.row(k).segment<3>(6 * body + 3) += sign * (kin.P.transpose() * r_cross_v).transpose();
        out.Ldot.row(k).segment<3>(6 * body) += sign * ud.transpose();
        out.Ldot.row(k).segment<3>(6 * body + 3) +=
            sign * (kin.P.transpose() * (r.cross(vd) + kin.omega.cross(v).cross(r)) +
                    kin.Pdot.transpose() * r_cross_v)
                       .transpose();
      }
    }
    out.lengths[k] = length;
  }

  // Rigid bodies (docs/model.md), with the mass m, first moment s = m c (c the centre of mass
  // in the body frame) and inertia I_O about the body origin, payload included:
  //   M_b = [[m I3, -R [s]x P], [P^T [s]x R^T, P^T I_O P]]
  //   h_b = [R (w x (w x s) + a x s); P^T (I_O a + w x I_O w)],  a = P' Theta'
  //   D_b = [-m g; -P^T (s x R^T g)],  C_b = [[0, -R ([w]x [s]x P + [s]x P')],
  //                                          [0, P^T (I_O P' + [w]x I_O P)]]
  // (s = 0, the centre of mass at the origin, gives blockdiag(m I3, P^T I P) and so on.)
  out.M.setZero();
  out.coriolis.setZero();
  out.h.setZero();
  out.D.setZero();
  out.gimbal_lock_body = -1;
  for (int b = 0; b < num_bodies(); ++b) {
    const Body& body = description_.bodies[b];
    const BodyKinematics& kin = out.bodies[b];
    double mass = body.mass;
    Vector3d s = body.mass * body.com;
    const Matrix3d c_cross = skew(body.com);
    Matrix3d inertia = body.inertia - body.mass * c_cross * c_cross;
    if (b == description_.payload.body) {
      const Vector3d& a = description_.payload.position;
      const Matrix3d a_cross = skew(a);
      mass += payload;
      s += payload * a;
      inertia += payload * (description_.payload.inertia_per_kg - a_cross * a_cross);
    }
    const Vector3d rates = Xd.segment<3>(6 * b + 3);
    const Vector3d alpha = kin.Pdot * rates;
    const Matrix3d IP = inertia * kin.P;
    const Vector3d I_omega = inertia * kin.omega;
    out.M.block<3, 3>(6 * b, 6 * b).diagonal().setConstant(mass);
    out.M.block<3, 3>(6 * b + 3, 6 * b + 3).noalias() = kin.P.transpose() * IP;
    out.h.segment<3>(6 * b + 3).noalias() =
        kin.P.transpose() * (inertia * alpha + kin.omega.cross(I_omega));
    out.coriolis.block<3, 3>(6 * b + 3, 6 * b + 3).noalias() =
        kin.P.transpose() * (inertia * kin.Pdot + skew(kin.omega) * IP);
    out.D.segment<3>(6 * b) = -mass * description_.gravity;
    if (s.squaredNorm() > 0.0) {
      const Matrix3d s_cross = skew(s);
      const Matrix3d coupling = -kin.R * s_cross * kin.P;
      out.M.block<3, 3>(6 * b, 6 * b + 3) = coupling;
      out.M.block<3, 3>(6 * b + 3, 6 * b) = coupling.transpose();
      out.h.segment<3>(6 * b) = kin.R * (kin.omega.cross(kin.omega.cross(s)) + alpha.cross(s));
      out.coriolis.block<3, 3>(6 * b, 6 * b + 3) =
          -kin.R * (skew(kin.omega) * s_cross * kin.P + s_cross * kin.Pdot);
      out.D.segment<3>(6 * b + 3) =
          -kin.P.transpose() * s.cross(kin.R.transpose() * description_.gravity);
    }
    if (out.gimbal_lock_body < 0 && std::abs(std::cos(X[6 * b + 4])) < kGimbalLockCos) {
      out.gimbal_lock_body = b;
    }
  }

  // Motors: Mt = M + L^T diag(j/r^2) L, Nt = L^T (diag(j/r^2) L' + diag(c/r^2) L).
  out.scratch_mn.noalias() = inertia_weight_.asDiagonal() * out.L;
  out.Mt.noalias() = out.L.transpose() * out.scratch_mn;
  out.Mt += out.M;
  out.scratch_mn.noalias() = inertia_weight_.asDiagonal() * out.Ldot;
  out.scratch_mn.noalias() += damping_weight_.asDiagonal() * out.L;
  out.Nt.noalias() = out.L.transpose() * out.scratch_mn;
  out.Mt_llt.compute(out.Mt);
}

VectorXd Robot::cable_lengths(const RefVec& X) const {
  require_vector("cable_lengths", "X", X, num_coordinates());
  ModelEvaluation ev = make_workspace();
  compute_points(X, VectorXd::Zero(num_coordinates()), ev);
  VectorXd lengths = VectorXd::Zero(num_cables());
  for (int k = 0; k < num_cables(); ++k) {
    RoutePulleyKinematics route;
    for (int i = cable_offsets_[k]; i + 1 < cable_offsets_[k + 1]; ++i) {
      if (route_radius_[i + 1] > 0.0) {  // as evaluate()
        route = route_segment("cable_lengths", k, i + 1, ev, X);
        lengths[k] += route.in_length;
        continue;
      }
      if (route_radius_[i] > 0.0) {
        lengths[k] += route_radius_[i] * route.wrap + route.out_length;
        continue;
      }
      lengths[k] += i == cable_offsets_[k] && pulleys_[k]
                        ? pulley_segment("cable_lengths", k, ev.points[i + 1], X).length
                        : (ev.points[i + 1] - ev.points[i]).norm();
    }
  }
  return lengths;
}

MatrixXd Robot::cable_jacobian(const RefVec& X) const {
  require_vector("cable_jacobian", "X", X, num_coordinates());
  ModelEvaluation ev = make_workspace();
  evaluate(X, VectorXd::Zero(num_coordinates()), 0.0, ev);
  return ev.L;
}

MatrixXd Robot::cable_jacobian_rate(const RefVec& X, const RefVec& Xd) const {
  require_vector("cable_jacobian_rate", "X", X, num_coordinates());
  require_vector("cable_jacobian_rate", "Xd", Xd, num_coordinates());
  ModelEvaluation ev = make_workspace();
  evaluate(X, Xd, 0.0, ev);
  return ev.Ldot;
}

std::vector<Eigen::Matrix3Xd> Robot::cable_points(const RefVec& X) const {
  require_vector("cable_points", "X", X, num_coordinates());
  ModelEvaluation ev = make_workspace();
  compute_points(X, VectorXd::Zero(num_coordinates()), ev);
  std::vector<Eigen::Matrix3Xd> result;
  for (int k = 0; k < num_cables(); ++k) {
    Eigen::Matrix3Xd pts(3, cable_offsets_[k + 1] - cable_offsets_[k]);
    for (int i = cable_offsets_[k]; i < cable_offsets_[k + 1]; ++i) {
      pts.col(i - cable_offsets_[k]) = ev.points[i];
    }
    result.push_back(std::move(pts));
  }
  return result;
}

std::vector<Eigen::Matrix3Xd> Robot::free_segments(const RefVec& X) const {
  require_vector("free_segments", "X", X, num_coordinates());
  ModelEvaluation ev = make_workspace();
  compute_points(X, VectorXd::Zero(num_coordinates()), ev);
  std::vector<Eigen::Matrix3Xd> result;
  for (int k = 0; k < num_cables(); ++k) {
    const int first = cable_offsets_[k], segments = cable_offsets_[k + 1] - first - 1;
    Eigen::Matrix3Xd ends(3, 2 * segments);
    RoutePulleyKinematics route;
    for (int i = first; i + 1 < cable_offsets_[k + 1]; ++i) {
      const int j = 2 * (i - first);
      ends.col(j) = ev.points[i];
      ends.col(j + 1) = ev.points[i + 1];
      if (route_radius_[i + 1] > 0.0) {
        route = route_segment("free_segments", k, i + 1, ev, X);
        ends.col(j + 1) = route.in_point;
      }
      if (route_radius_[i] > 0.0) ends.col(j) = route.out_point;
      if (i == first && pulleys_[k] && route_radius_[i + 1] == 0.0) {
        ends.col(j) = pulley_segment("free_segments", k, ev.points[i + 1], X).leave_point;
      }
    }
    result.push_back(std::move(ends));
  }
  return result;
}

std::vector<PulleyState> Robot::pulley_states(const RefVec& X, const RefVec& Xd) const {
  require_vector("pulley_states", "X", X, num_coordinates());
  require_vector("pulley_states", "Xd", Xd, num_coordinates());
  ModelEvaluation ev = make_workspace();
  compute_points(X, Xd, ev);
  std::vector<PulleyState> states;
  for (int k = 0; k < num_cables(); ++k) {
    const int first = cable_offsets_[k];
    if (pulleys_[k] && pulleys_[k]->radius() > 0.0) {
      // The swivel pulley on the ground: the rates are the gradients times p'.
      const PulleyKinematics pk = pulley_segment("pulley_states", k, ev.points[first + 1], X);
      const Vector3d& pd = ev.point_velocities[first + 1];
      PulleyState st;
      st.cable = k;
      st.waypoint = 0;
      st.radius = pulleys_[k]->radius();
      st.swivel = pk.swivel;
      st.swivel_rate = pk.dswivel_dp.dot(pd);
      st.wrap = pk.wrap;
      st.wrap_rate = pk.dwrap_dp.dot(pd);
      st.in_point = ev.points[first];
      st.out_point = pk.leave_point;
      st.centre = pk.centre;
      states.push_back(st);
    }
    for (int i = first + 1; i + 1 < cable_offsets_[k + 1]; ++i) {
      if (!(route_radius_[i] > 0.0)) continue;
      const RoutePulleyKinematics route = route_segment("pulley_states", k, i, ev, X);
      PulleyState st;
      st.cable = k;
      st.waypoint = i - first;
      st.radius = route_radius_[i];
      st.swivel = std::numeric_limits<double>::quiet_NaN();
      st.swivel_rate = std::numeric_limits<double>::quiet_NaN();
      st.wrap = route.wrap;
      st.wrap_rate = route.wrap_rate;
      st.in_point = route.in_point;
      st.out_point = route.out_point;
      st.centre = ev.points[i];
      states.push_back(st);
    }
  }
  return states;
}

VectorXd Robot::motor_speeds(const RefVec& X, const RefVec& Xd) const {
  return on_evaluation(*this, "motor_speeds", X, Xd, 0.0, num_cables(),
                       [this](ModelEvaluation& ev, OutVec speeds) { motor_speeds(ev, speeds); });
}

void Robot::motor_speeds(const ModelEvaluation& ev, OutVec speeds) const {
  check_workspace("motor_speeds", ev);
  require_size("motor_speeds", "speeds", speeds.size(), num_cables());
  for (int k = 0; k < num_cables(); ++k) {
    speeds[k] = motor_speed(ev, k, drum_radius_[k]);
  }
}

void Robot::motor_speeds(const RefVec& X, const RefVec& Xd, ModelEvaluation& ws,
                         OutVec speeds) const {
  require_vector("motor_speeds", "X", X, num_coordinates());
  require_vector("motor_speeds", "Xd", Xd, num_coordinates());
  check_workspace("motor_speeds", ws);
  require_size("motor_speeds", "speeds", speeds.size(), num_cables());
  compute_points(X, Xd, ws);
  // l_k' = sum over the segments a -> b of u . (x_b' - x_a') (= L X', as in evaluate()).
  for (int k = 0; k < num_cables(); ++k) {
    double rate = 0.0;
    RoutePulleyKinematics route;
    for (int i = cable_offsets_[k]; i + 1 < cable_offsets_[k + 1]; ++i) {
      if (route_radius_[i + 1] > 0.0 || route_radius_[i] > 0.0) {  // as evaluate()
        if (route_radius_[i + 1] > 0.0) route = route_segment("motor_speeds", k, i + 1, ws, X);
        const Vector3d& u = route_radius_[i + 1] > 0.0 ? route.in_direction : route.out_direction;
        rate += u.dot(ws.point_velocities[i + 1] - ws.point_velocities[i]);
        continue;
      }
      if (i == cable_offsets_[k] && pulleys_[k]) {  // over the pulley: l' = e . p' (as evaluate())
        rate += pulley_segment("motor_speeds", k, ws.points[i + 1], X)
                    .direction.dot(ws.point_velocities[i + 1] - ws.point_velocities[i]);
        continue;
      }
      const Vector3d d = ws.points[i + 1] - ws.points[i];
      const double s = d.norm();
      if (!(s > kMinSegmentLength)) {
        throw std::runtime_error("motor_speeds fails: segment " +
                                 std::to_string(i - cable_offsets_[k]) + " of cable '" +
                                 description_.cables[k].name +
                                 "' has zero length at this pose, so its direction is undefined");
      }
      rate += d.dot(ws.point_velocities[i + 1] - ws.point_velocities[i]) / s;
    }
    speeds[k] = -rate / drum_radius_[k];
  }
}

void Robot::reach_box(Vector3d& lower, Vector3d& upper) const {
  ModelEvaluation ws = make_workspace();
  const VectorXd X = home();
  compute_points(X, VectorXd::Zero(num_coordinates()), ws);
  lower = X.head<3>();  // the body origins at home too (a robot may have no cable)
  upper = lower;
  for (int b = 0; b < num_bodies(); ++b) {
    lower = lower.cwiseMin(X.segment<3>(6 * b));
    upper = upper.cwiseMax(X.segment<3>(6 * b));
  }
  for (const Vector3d& p : ws.points) {
    lower = lower.cwiseMin(p);
    upper = upper.cwiseMax(p);
  }
  const double margin = (upper - lower).maxCoeff();
  lower.array() -= margin;
  upper.array() += margin;
}

VectorXd Robot::torque_limits(const RefVec& speeds) const {
  VectorXd limits(num_cables());
  torque_limits(speeds, limits);
  return limits;
}

void Robot::torque_limits(const RefVec& speeds, OutVec limits) const {
  require_vector("torque_limits", "speeds", speeds, num_cables());
  require_size("torque_limits", "limits", limits.size(), num_cables());
  for (int k = 0; k < num_cables(); ++k) {
    limits[k] = description_.cables[k].motor.torque_limit(speeds[k]);
  }
}

// ---- dynamics --------------------------------------------------------------------------

MatrixXd Robot::mass_matrix(const RefVec& X, double payload) const {
  require_vector("mass_matrix", "X", X, num_coordinates());
  require_payload("mass_matrix", payload);
  ModelEvaluation ev = make_workspace();
  evaluate(X, VectorXd::Zero(num_coordinates()), payload, ev);
  return ev.M;
}

VectorXd Robot::forward_dynamics(const RefVec& X, const RefVec& Xd, const RefVec& tau,
                                 double payload) const {
  require_vector("forward_dynamics", "tau", tau, num_cables());
  return on_evaluation(*this, "forward_dynamics", X, Xd, payload, num_coordinates(),
                       [&](ModelEvaluation& ev, OutVec Xdd) { forward_dynamics(ev, tau, Xdd); });
}

void Robot::forward_dynamics(ModelEvaluation& ev, const RefVec& tau, OutVec Xdd) const {
  check_workspace("forward_dynamics", ev);
  require_vector("forward_dynamics", "tau", tau, num_cables());
  require_size("forward_dynamics", "Xdd", Xdd.size(), num_coordinates());
  require_no_gimbal_lock("forward_dynamics", description_, ev);
  if (ev.Mt_llt.info() != Eigen::Success) {
    throw std::runtime_error(
        "forward_dynamics fails: the motor-augmented mass matrix Mt is "
        "not positive definite");
  }
  // (Products are accumulated with the sign flipped at the end: Eigen evaluates a negated
  // product into a temporary.)
  ev.scratch_m = tau.cwiseQuotient(drum_radius_);
  Xdd.noalias() = ev.L.transpose() * ev.scratch_m;
  Xdd.noalias() += ev.Nt * ev.Xd;
  Xdd += ev.h;
  Xdd += ev.D;
  Xdd = -Xdd;
  ev.Mt_llt.solveInPlace(Xdd);
  require_finite_result("forward_dynamics", "accelerations", Xdd);
}

VectorXd Robot::forward_dynamics_tensions(const RefVec& X, const RefVec& Xd, const RefVec& T,
                                          double payload) const {
  require_vector("forward_dynamics_tensions", "T", T, num_cables());
  return on_evaluation(
      *this, "forward_dynamics_tensions", X, Xd, payload, num_coordinates(),
      [&](ModelEvaluation& ev, OutVec Xdd) { forward_dynamics_tensions(ev, T, Xdd); });
}

void Robot::forward_dynamics_tensions(ModelEvaluation& ev, const RefVec& T, OutVec Xdd) const {
  check_workspace("forward_dynamics_tensions", ev);
  require_vector("forward_dynamics_tensions", "T", T, num_cables());
  require_size("forward_dynamics_tensions", "Xdd", Xdd.size(), num_coordinates());
  require_no_gimbal_lock("forward_dynamics_tensions", description_, ev);
  Xdd.noalias() = ev.L.transpose() * T;
  Xdd += ev.h;
  Xdd += ev.D;
  Xdd = -Xdd;
  // M is block diagonal over the bodies (6 x 6 each; coupled translation and rotation when a
  // centre of mass is away from its body's origin).
  for (int b = 0; b < num_bodies(); ++b) {
    const Eigen::LLT<Eigen::Matrix<double, 6, 6>> block(ev.M.block<6, 6>(6 * b, 6 * b));
    if (block.info() != Eigen::Success) {
      throw std::runtime_error(
          "forward_dynamics_tensions fails: the mass matrix "
          "of body '" +
          description_.bodies[b].name + "' is not positive definite");
    }
    Xdd.segment<6>(6 * b) = block.solve(Xdd.segment<6>(6 * b));
  }
  require_finite_result("forward_dynamics_tensions", "accelerations", Xdd);
}

TensionStatus Robot::solve_tensions(const char* function, ModelEvaluation& ev, const RefMat& L,
                                    TensionMethod method, OutVec tensions) const {
  // Solves L^T T = w, w = ev.scratch_n. The unique solution (m = n) and the `nearest`
  // distribution use the column-pivoted QR L P = Q R (R1 its n x n top): R1^T (Q^T T)_top =
  // P^T w fixes the top of Q^T T; its bottom (m > n) is free and is set to that of Q^T T_ref,
  // which makes T the solution closest to T_ref = T_min + 1 N. The bounded methods (m > n)
  // are in TensionDistributor.
  const Index n = num_free_coordinates(), m = num_cables();
  if (m < n) {
    throw std::runtime_error(std::string(function) + " fails: the robot has " + std::to_string(m) +
                             " cables for " + std::to_string(n) +
                             " coordinates, so cable tensions cannot produce an arbitrary "
                             "motion (L^T is rank deficient)");
  }
  // The equations of the free coordinates only (all of them unless a body's dofs say so).
  for (Index j = 0; j < n; ++j) {
    ev.L_free.col(j) = L.col(free_coordinates_[j]);
    ev.wrench_free[j] = ev.scratch_n[free_coordinates_[j]];
  }
  ev.jacobian_qr.compute(ev.L_free);
  const auto R1 = ev.jacobian_qr.matrixQR().topLeftCorner(n, n);
  const double condition =
      triangular_condition_estimate(R1, ev.scratch_f2, ev.scratch_f3, ev.scratch_f4);
  if (!(condition < kMaxJacobianCondition)) {
    throw std::runtime_error(std::string(function) +
                             " fails: the cable Jacobian L is singular at this pose "
                             "(estimated condition number " +
                             format_number(condition) + ", limit " +
                             format_number(kMaxJacobianCondition) +
                             "): the cables cannot hold every direction of motion");
  }
  TensionStatus bounded;
  if (m > n && method != TensionMethod::nearest) {
    bounded =
        ev.tension_solver.solve(method, ev.L_free, ev.wrench_free, tension_lower_, tension_upper_,
                                tension_reference_, tension_weights_, tensions);
    if (bounded.feasible) {
      require_finite_result(function, "tensions", tensions);
      return bounded;
    }
    // No distribution within the bounds: return the nearest one (below), computed by the QR
    // as for method `nearest` (better conditioned than the solver's normal equations).
  }
  if (m > n) {
    tensions = tension_reference_;
    apply_householder_q(ev.jacobian_qr.matrixQR(), ev.jacobian_qr.hCoeffs(), tensions, true);
  }
  ev.scratch_f2 = ev.jacobian_qr.colsPermutation().transpose() * ev.wrench_free;
  R1.triangularView<Eigen::Upper>().transpose().solveInPlace(ev.scratch_f2);
  tensions.head(n) = ev.scratch_f2;
  apply_householder_q(ev.jacobian_qr.matrixQR(), ev.jacobian_qr.hCoeffs(), tensions, false);
  require_finite_result(function, "tensions", tensions);
  if (m > n && method != TensionMethod::nearest) {
    bounded.value = tensions[bounded.cable];
    return bounded;
  }
  return check_tension_bounds(tensions, tension_lower_, tension_upper_, method, m == n);
}

TensionStatus Robot::distribute_tensions(ModelEvaluation& ev, const RefVec& wrench,
                                         TensionMethod method, OutVec tensions) const {
  check_workspace("distribute_tensions", ev);
  require_vector("distribute_tensions", "wrench", wrench, num_coordinates());
  require_size("distribute_tensions", "tensions", tensions.size(), num_cables());
  if (has_cable_weight(description_)) {
    return sagging_distribute_tensions(*this, ev, wrench, method, tensions);
  }
  ev.scratch_n = wrench;
  return solve_tensions("distribute_tensions", ev, ev.L, method, tensions);
}

TensionStatus Robot::distribute_tensions_along(ModelEvaluation& ev, const RefMat& L_static,
                                               const RefVec& wrench, TensionMethod method,
                                               OutVec tensions) const {
  check_workspace("distribute_tensions", ev);
  require_vector("distribute_tensions", "wrench", wrench, num_coordinates());
  require_size("distribute_tensions", "tensions", tensions.size(), num_cables());
  if (L_static.rows() != num_cables() || L_static.cols() != num_coordinates()) {
    throw std::invalid_argument(
        "distribute_tensions fails: L_static has shape " + std::to_string(L_static.rows()) + " x " +
        std::to_string(L_static.cols()) + ", expected " + std::to_string(num_cables()) + " x " +
        std::to_string(num_coordinates()));
  }
  ev.scratch_n = wrench;
  return solve_tensions("distribute_tensions", ev, L_static, method, tensions);
}

void Robot::torques_from_tensions(const ModelEvaluation& ev, const RefVec& Xdd,
                                  const RefVec& tensions, OutVec torques) const {
  // tau = r T + j beta'' + c beta'.
  for (int k = 0; k < num_cables(); ++k) {
    const double r = drum_radius_[k];
    const double speed = motor_speed(ev, k, r);
    const double acceleration = motor_acceleration(ev, Xdd, k, r);
    torques[k] = r * tensions[k] + rotor_inertia_[k] * acceleration + damping_[k] * speed;
  }
  require_finite_result("inverse_dynamics", "torques", torques);
}

InverseDynamicsResult Robot::inverse_dynamics(const RefVec& X, const RefVec& Xd, const RefVec& Xdd,
                                              double payload) const {
  require_vector("inverse_dynamics", "X", X, num_coordinates());
  require_vector("inverse_dynamics", "Xd", Xd, num_coordinates());
  require_vector("inverse_dynamics", "Xdd", Xdd, num_coordinates());
  require_payload("inverse_dynamics", payload);
  ModelEvaluation ev = make_workspace();
  evaluate(X, Xd, payload, ev);
  InverseDynamicsResult result;
  result.tensions.resize(num_cables());
  result.torques.resize(num_cables());
  result.status = inverse_dynamics(ev, Xdd, result.tensions, result.torques);
  return result;
}

InverseDynamicsResult Robot::inverse_dynamics(const RefVec& X, const RefVec& Xd, const RefVec& Xdd,
                                              double payload, TensionMethod method) const {
  require_vector("inverse_dynamics", "X", X, num_coordinates());
  require_vector("inverse_dynamics", "Xd", Xd, num_coordinates());
  require_vector("inverse_dynamics", "Xdd", Xdd, num_coordinates());
  require_payload("inverse_dynamics", payload);
  ModelEvaluation ev = make_workspace();
  evaluate(X, Xd, payload, ev);
  InverseDynamicsResult result;
  result.tensions.resize(num_cables());
  result.torques.resize(num_cables());
  result.status = inverse_dynamics(ev, Xdd, method, result.tensions, result.torques);
  return result;
}

TensionStatus Robot::inverse_dynamics(ModelEvaluation& ev, const RefVec& Xdd, OutVec tensions,
                                      OutVec torques) const {
  return inverse_dynamics(ev, Xdd, description_.tension_method, tensions, torques);
}

TensionStatus Robot::inverse_dynamics(ModelEvaluation& ev, const RefVec& Xdd, TensionMethod method,
                                      OutVec tensions, OutVec torques) const {
  check_workspace("inverse_dynamics", ev);
  require_vector("inverse_dynamics", "Xdd", Xdd, num_coordinates());
  require_size("inverse_dynamics", "tensions", tensions.size(), num_cables());
  require_size("inverse_dynamics", "torques", torques.size(), num_cables());
  // L^T T = -(M X'' + h + D)
  ev.scratch_n.noalias() = ev.M * Xdd;
  ev.scratch_n += ev.h;
  ev.scratch_n += ev.D;
  ev.scratch_n = -ev.scratch_n;
  const TensionStatus status = solve_tensions("inverse_dynamics", ev, ev.L, method, tensions);
  torques_from_tensions(ev, Xdd, tensions, torques);
  return status;
}

VectorXd Robot::static_tensions(const RefVec& X, double payload) const {
  require_vector("static_tensions", "X", X, num_coordinates());
  require_payload("static_tensions", payload);
  ModelEvaluation ev = make_workspace();
  evaluate(X, VectorXd::Zero(num_coordinates()), payload, ev);
  VectorXd tensions(num_cables());
  static_tensions(ev, tensions);
  return tensions;
}

TensionStatus Robot::static_tensions(ModelEvaluation& ev, OutVec tensions) const {
  return static_tensions(ev, description_.tension_method, tensions);
}

TensionStatus Robot::static_tensions(ModelEvaluation& ev, TensionMethod method,
                                     OutVec tensions) const {
  check_workspace("static_tensions", ev);
  require_size("static_tensions", "tensions", tensions.size(), num_cables());
  ev.scratch_n = -ev.D;                  // h and M X'' vanish at rest
  if (has_cable_weight(description_)) {  // the catenaries' statics (docs/sag.md)
    return sagging_distribute_tensions(*this, ev, ev.scratch_n, method, tensions);
  }
  return solve_tensions("static_tensions", ev, ev.L, method, tensions);
}

VectorXd Robot::tensions_from_torques(const RefVec& X, const RefVec& Xd, const RefVec& Xdd,
                                      const RefVec& tau) const {
  require_vector("tensions_from_torques", "X", X, num_coordinates());
  require_vector("tensions_from_torques", "Xd", Xd, num_coordinates());
  ModelEvaluation ev = make_workspace();
  evaluate(X, Xd, 0.0, ev);
  VectorXd tensions(num_cables());
  tensions_from_torques(ev, Xdd, tau, tensions);
  return tensions;
}

void Robot::tensions_from_torques(const ModelEvaluation& ev, const RefVec& Xdd, const RefVec& tau,
                                  OutVec tensions) const {
  check_workspace("tensions_from_torques", ev);
  require_vector("tensions_from_torques", "Xdd", Xdd, num_coordinates());
  require_vector("tensions_from_torques", "tau", tau, num_cables());
  require_size("tensions_from_torques", "tensions", tensions.size(), num_cables());
  // T = (tau - j beta'' - c beta')/r
  for (int k = 0; k < num_cables(); ++k) {
    const double r = drum_radius_[k];
    const double speed = motor_speed(ev, k, r);
    const double acceleration = motor_acceleration(ev, Xdd, k, r);
    tensions[k] = (tau[k] - rotor_inertia_[k] * acceleration - damping_[k] * speed) / r;
  }
}

double Robot::wrench_condition_number(const RefVec& X) const {
  require_vector("wrench_condition_number", "X", X, num_coordinates());
  if (num_cables() < num_coordinates()) return std::numeric_limits<double>::infinity();
  const MatrixXd L = cable_jacobian(X);
  const Eigen::JacobiSVD<MatrixXd> svd(L);
  const VectorXd& s = svd.singularValues();
  const double smallest = s[s.size() - 1];
  if (!(smallest > 0.0)) return std::numeric_limits<double>::infinity();
  return s[0] / smallest;
}

}  // namespace cablerobot
