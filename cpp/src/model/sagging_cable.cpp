// Cables with weight in statics (equations in cablerobot/model/sagging_cable.hpp).
#include "cablerobot/model/sagging_cable.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "cablerobot/base/format.hpp"
#include "cablerobot/model/robot.hpp"

namespace cablerobot {
namespace {

using Eigen::Index;
using Eigen::Matrix2d;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxFixedPointIterations = 200;
constexpr double kFixedPointTolerance = 1e-10;  // relative, on the winch-end tensions

double angle_between(const Vector3d& a, const Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The cable's data for the statics: EA (+inf rigid), w = mu |g|.
double cable_ea(const Cable& cable) { return cable.axial_stiffness.value_or(kInf); }

bool weighted(const Cable& cable, double g) { return cable.mass_per_length > 0.0 && g > 0.0; }

}  // namespace

CableSpan cable_span(const Vector3d& start, const Vector3d& end, const Vector3d& gravity) {
  CableSpan span;
  span.up = -gravity.normalized();
  const Vector3d d = end - start;
  span.chord = d.norm();
  span.vertical_span = d.dot(span.up);
  const Vector3d horizontal = d - span.vertical_span * span.up;
  span.horizontal_span = horizontal.norm();
  if (!(span.horizontal_span > 1e-9 * span.chord)) {
    throw CatenaryError("a cable with weight is vertical here (horizontal span " +
                        format_number(span.horizontal_span) + " m over a chord of " +
                        format_number(span.chord) +
                        " m): its catenary has no plane, the sag model does not apply");
  }
  span.horizontal = horizontal / span.horizontal_span;
  return span;
}

SaggingCable sagging_cable(const CableSpan& span, double H, double EA, double w,
                           const Vector2d* guess) {
  const double l = span.horizontal_span, h = span.vertical_span, c = span.chord;
  if (!(std::isfinite(H) && H > 0.0)) {
    throw std::invalid_argument("sagging_cable: H must be finite and > 0 N, got " +
                                format_number(H));
  }
  if (!(EA > 0.0) || !(std::isfinite(w) && w >= 0.0) || !(l > 0.0) || !std::isfinite(h)) {
    throw std::invalid_argument("sagging_cable: expected EA > 0, w >= 0 and l > 0, got EA " +
                                format_number(EA) + " N, w " + format_number(w) + " N/m, l " +
                                format_number(l) + " m");
  }
  double Va, L0;
  if (guess != nullptr && (*guess)(1) > 0.0) {
    Va = (*guess)(0);
    L0 = (*guess)(1);
  } else {
    const double T = H * c / l;
    const double length = c + w * w * std::pow(l, 6) / (24.0 * H * H * c * c * c);
    L0 = length / (1.0 + T / EA);
    Va = H * h / l - 0.5 * w * L0;
  }
  const Vector2d target(l, h);
  auto residual = [&](double va, double l0, Matrix2d& J) {
    Matrix2d Jk;
    const Vector2d r = catenary_spans(H, va, l0, EA, w, &Jk) - target;
    const double Vb = va + w * l0, Tb = std::hypot(H, Vb);
    const double f = 1.0 / EA + 1.0 / Tb;
    J.col(0) = Jk.col(1);
    J.col(1) = Vector2d(H * f, Vb * f);
    return r;
  };
  Matrix2d J;
  Vector2d r = residual(Va, L0, J);
  double norm = r.norm();
  int it = 0;
  const double tol = 1e-12 * (l + std::abs(h) + c);
  for (; it < 100 && norm > tol; ++it) {
    const Vector2d step = -J.partialPivLu().solve(r);
    double alpha = 1.0;
    bool accepted = false;
    for (int halving = 0; halving < 60; ++halving, alpha *= 0.5) {
      const double va = Va + alpha * step(0), l0 = L0 + alpha * step(1);
      if (!(l0 > 0.0)) continue;
      Matrix2d Jn;
      const Vector2d rn = residual(va, l0, Jn);
      if (rn.norm() < norm) {
        Va = va;
        L0 = l0;
        r = rn;
        J = Jn;
        norm = rn.norm();
        accepted = true;
        break;
      }
    }
    if (!accepted) break;
  }
  // A very slack cable (H far below w L0) stalls at rounding above the tolerance: 1e3 of it
  // (1e-9 of the spans) is accepted after a stall.
  if (!(norm <= tol) && !(it < 100 && norm <= 1e3 * tol)) {
    throw CatenaryError("sagging_cable: Newton did not converge (residual " + format_number(norm) +
                        " m after " + std::to_string(it) + " iterations) for spans " +
                        format_number(l) + ", " + format_number(h) + " m and H " +
                        format_number(H) + " N");
  }
  SaggingCable s;
  s.H = H;
  s.V_start = Va;
  s.V_end = Va + w * L0;
  s.T_start = std::hypot(H, s.V_start);
  s.T_end = std::hypot(H, s.V_end);
  s.unstrained_length = L0;
  s.iterations = it;
  const Vector3d& ex = span.horizontal;
  const Vector3d& ez = span.up;
  s.start_tangent = (H * ex + s.V_start * ez) / s.T_start;
  s.end_tangent = (H * ex + s.V_end * ez) / s.T_end;
  const Vector3d chord = (l * ex + h * ez) / c;
  s.start_angle = angle_between(s.start_tangent, chord);
  s.end_angle = angle_between(s.end_tangent, chord);
  if (w > 0.0) {
    // The farthest point from the chord has its tangent parallel to it: V(s)/H = h/l.
    const double at = std::clamp((H * h / l - Va) / w, 0.0, L0);
    if (at > 0.0) {
      const Vector2d p = catenary_spans(H, Va, at, EA, w);
      s.sag = std::abs(p(0) * h - p(1) * l) / c;
    }
  }
  Matrix2d Jk;
  catenary_spans(H, Va, L0, EA, w, &Jk);
  s.plane_stiffness = Jk.inverse();
  Eigen::Matrix<double, 3, 2> E;
  E.col(0) = ex;
  E.col(1) = ez;
  const Vector3d ey = ez.cross(ex);
  s.stiffness = E * s.plane_stiffness * E.transpose() + (H / l) * ey * ey.transpose();
  return s;
}

SaggingCable sagging_cable_from_tension(const CableSpan& span, double T_start, double EA,
                                        double w) {
  if (!(std::isfinite(T_start) && T_start > 0.0)) {
    throw std::invalid_argument(
        "sagging_cable_from_tension: T_start must be finite and > 0 N, "
        "got " +
        format_number(T_start));
  }
  double H0 = T_start * span.horizontal_span / span.chord;
  SaggingCable s0 = sagging_cable(span, H0, EA, w);
  if (s0.T_start == T_start) return s0;
  // The second point: scale H by the tension's ratio (exact for a straight cable).
  double H1 = H0 * T_start / s0.T_start;
  for (int it = 0; it < 100; ++it) {
    const Vector2d guess(s0.V_start, s0.unstrained_length);
    const SaggingCable s1 = sagging_cable(span, H1, EA, w, &guess);
    const double r1 = s1.T_start - T_start;
    if (std::abs(r1) <= 1e-13 * T_start) return s1;
    const double slope = (s1.T_start - s0.T_start) / (H1 - H0);
    double next = slope > 0.0 ? H1 - r1 / slope : H1 * T_start / s1.T_start;
    if (!(next > 0.0)) next = 0.5 * H1;
    H0 = H1;
    s0 = s1;
    H1 = next;
    if (H1 == H0) return s1;
  }
  throw CatenaryError("sagging_cable_from_tension: no catenary with the tension " +
                      format_number(T_start) + " N at its start over the spans " +
                      format_number(span.horizontal_span) + ", " +
                      format_number(span.vertical_span) +
                      " m (too low a tension to span the gap, or no convergence)");
}

void SagScratch::resize(int cables_, int coordinates) {
  L_static = Eigen::MatrixXd::Zero(cables_, coordinates);
  wrench = Eigen::VectorXd::Zero(coordinates);
  shifted = Eigen::VectorXd::Zero(coordinates);
  offset = Eigen::VectorXd::Zero(cables_);
  horizontal = Eigen::VectorXd::Zero(cables_);
  spans.assign(static_cast<std::size_t>(cables_), CableSpan());
  cables.assign(static_cast<std::size_t>(cables_), SaggingCable());
  iterations = 0;
}

bool has_cable_weight(const RobotDescription& description) {
  const double g = description.gravity.norm();
  for (const Cable& cable : description.cables) {
    if (weighted(cable, g)) return true;
  }
  return false;
}

void validate_cable_weight(const RobotDescription& d) {
  for (std::size_t k = 0; k < d.cables.size(); ++k) {
    const Cable& cable = d.cables[k];
    const std::string where = "Robot fails: " + (d.source.empty() ? d.name : d.source) +
                              ": cables[" + std::to_string(k) + "].mass_per_length (cable '" +
                              cable.name + "'): ";
    const double mu = cable.mass_per_length;
    if (!(std::isfinite(mu) && mu >= 0.0)) {
      throw std::invalid_argument(where + "expected a mass per length >= 0 kg/m, got " +
                                  format_number(mu));
    }
    if (mu == 0.0) continue;
    const std::size_t last = cable.route.size() - 1;
    bool one_span = cable.route[last].body != kGround;
    for (std::size_t i = 0; i < last; ++i) one_span = one_span && cable.route[i].body == kGround;
    if (!one_span) {
      throw std::invalid_argument(where +
                                  "a cable with weight needs a route of ground points ending on "
                                  "a body (one free span)");
    }
    if (cable.pulley) {
      throw std::invalid_argument(where + "a cable with weight over a pulley is not modelled");
    }
  }
}

TensionStatus sagging_distribute_tensions(const Robot& robot, ModelEvaluation& ev,
                                          const Eigen::Ref<const Eigen::VectorXd>& wrench,
                                          TensionMethod method,
                                          Eigen::Ref<Eigen::VectorXd> tensions) {
  const RobotDescription& d = robot.description();
  const double g = d.gravity.norm();
  const int m = robot.num_cables();
  SagScratch& s = ev.sag;
  s.wrench = wrench;
  s.iterations = 0;
  // The straight cables' distribution starts the fixed point.
  TensionStatus status = robot.distribute_tensions_along(ev, ev.L, s.wrench, method, tensions);
  s.L_static = ev.L;
  s.offset.setZero();
  for (int k = 0; k < m; ++k) {
    const Cable& cable = d.cables[k];
    if (!weighted(cable, g)) continue;
    const Waypoint& end = cable.route.back();
    const BodyKinematics& kin = ev.bodies[end.body];
    const Vector3d B = ev.X.segment<3>(6 * end.body) + kin.R * end.position;
    s.spans[k] = cable_span(cable.route[cable.route.size() - 2].position, B, d.gravity);
    s.horizontal[k] = tensions[k] * s.spans[k].horizontal_span / s.spans[k].chord;
  }
  auto no_catenary = [&](int k) {
    TensionStatus bad;
    bad.feasible = false;
    bad.method = method;
    bad.cable = k;
    bad.upper = false;
    bad.bound = robot.tension_lower()[k];
    bad.value = tensions[k];
    bad.proven = false;
    return bad;
  };
  // Relaxation: the step to the next H is halved while the tensions' change grows (a slack
  // cable's direction turns fast with its tension and a full step can overshoot).
  double relaxation = 1.0, previous_change = std::numeric_limits<double>::infinity();
  for (int it = 1; it <= kMaxFixedPointIterations; ++it) {
    for (int k = 0; k < m; ++k) {
      const Cable& cable = d.cables[k];
      if (!weighted(cable, g)) continue;
      if (!(s.horizontal[k] > 0.0)) return no_catenary(k);
      SaggingCable& sc = s.cables[k];
      const Vector2d guess(sc.V_start, sc.unstrained_length);
      try {
        sc = sagging_cable(s.spans[k], s.horizontal[k], cable_ea(cable), cable.mass_per_length * g,
                           it > 1 ? &guess : nullptr);
      } catch (const CatenaryError& error) {
        // From an out-of-bounds distribution (a cable nearly slack): that infeasibility.
        if (!status.feasible) return status;
        throw CatenaryError("static tensions fail: cable '" + cable.name + "': " + error.what());
      }
      s.offset[k] = sc.T_end - sc.T_start;
      const Waypoint& end = cable.route.back();
      const BodyKinematics& kin = ev.bodies[end.body];
      const Vector3d v = kin.R.transpose() * sc.end_tangent;
      s.L_static.row(k).setZero();
      s.L_static.row(k).segment<3>(6 * end.body) = sc.end_tangent.transpose();
      s.L_static.row(k).segment<3>(6 * end.body + 3) =
          (kin.P.transpose() * end.position.cross(v)).transpose();
    }
    s.shifted = s.wrench;
    s.shifted.noalias() -= s.L_static.transpose() * s.offset;
    status = robot.distribute_tensions_along(ev, s.L_static, s.shifted, method, tensions);
    double change = 0.0, scale = 1.0;
    for (int k = 0; k < m; ++k) {
      if (!weighted(d.cables[k], g)) continue;
      change = std::max(change, std::abs(tensions[k] - s.cables[k].T_start));
      scale = std::max(scale, std::abs(tensions[k]));
    }
    s.iterations = it;
    if (change <= kFixedPointTolerance * scale) return status;
    relaxation = change > previous_change ? std::max(0.5 * relaxation, 1.0 / 64.0)
                                          : std::min(1.0, 2.0 * relaxation);
    previous_change = change;
    for (int k = 0; k < m; ++k) {
      if (!weighted(d.cables[k], g)) continue;
      const SaggingCable& sc = s.cables[k];
      const double target = (tensions[k] + s.offset[k]) * sc.H / sc.T_end;
      s.horizontal[k] = sc.H + relaxation * (target - sc.H);
    }
  }
  // No consistent catenaries and the last distribution out of bounds: the pose is reported as
  // that distribution's infeasibility (the iterates never met the bounds); in bounds but not
  // converged is a numerical failure.
  if (!status.feasible) return status;
  throw CatenaryError("static tensions fail: the catenaries' fixed point did not converge in " +
                      std::to_string(kMaxFixedPointIterations) +
                      " iterations (the cables sag too much for the straight start)");
}

SagReport sag_report(const Robot& robot, const Eigen::Ref<const Eigen::VectorXd>& X,
                     double payload) {
  const int m = robot.num_cables(), n = robot.num_coordinates();
  if (X.size() != n || !X.allFinite()) {
    throw std::invalid_argument("sag_report fails: X must be " + std::to_string(n) +
                                " finite numbers");
  }
  ModelEvaluation ev = robot.make_workspace();
  robot.evaluate(X, Eigen::VectorXd::Zero(n), payload, ev);
  SagReport r;
  r.tensions = Eigen::VectorXd::Zero(m);
  r.status = robot.static_tensions(ev, r.tensions);
  r.end_tensions = r.tensions;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.horizontal_forces = Eigen::VectorXd::Constant(m, nan);
  r.sag = Eigen::VectorXd::Zero(m);
  r.sag_ratio = Eigen::VectorXd::Zero(m);
  r.end_angle = Eigen::VectorXd::Zero(m);
  r.start_angle = Eigen::VectorXd::Zero(m);
  r.unstrained_length = Eigen::VectorXd::Constant(m, nan);
  r.chord = Eigen::VectorXd::Constant(m, nan);
  const bool sagging = has_cable_weight(robot.description());
  r.iterations = sagging ? ev.sag.iterations : 0;
  const double g = robot.description().gravity.norm();
  if (sagging) {
    RobotDescription straight = robot.description();
    for (Cable& cable : straight.cables) cable.mass_per_length = 0.0;
    r.straight_tensions = Robot(straight).static_tensions(X, payload);
  } else {
    r.straight_tensions = r.tensions;
  }
  const std::vector<Eigen::Matrix3Xd> points = robot.cable_points(X);
  for (int k = 0; k < m; ++k) {
    const Cable& cable = robot.description().cables[k];
    const Eigen::Matrix3Xd& p = points[static_cast<std::size_t>(k)];
    const Vector3d d = p.col(p.cols() - 1) - p.col(p.cols() - 2);
    r.chord[k] = d.norm();
    if (sagging && weighted(cable, g)) {
      const SaggingCable& sc = ev.sag.cables[k];
      r.end_tensions[k] = sc.T_end;
      r.horizontal_forces[k] = sc.H;
      r.sag[k] = sc.sag;
      r.sag_ratio[k] = sc.sag / r.chord[k];
      r.end_angle[k] = sc.end_angle;
      r.start_angle[k] = sc.start_angle;
      r.unstrained_length[k] = sc.unstrained_length;
      continue;
    }
    if (g > 0.0) {
      const Vector3d up = -robot.description().gravity / g;
      r.horizontal_forces[k] = r.tensions[k] * (d - d.dot(up) * up).norm() / r.chord[k];
    }
    if (cable.axial_stiffness && r.tensions[k] > -*cable.axial_stiffness) {
      r.unstrained_length[k] =
          r.chord[k] * *cable.axial_stiffness / (*cable.axial_stiffness + r.tensions[k]);
    }
  }
  return r;
}

}  // namespace cablerobot
