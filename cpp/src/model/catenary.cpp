// Irvine's elastic catenary (equations in cablerobot/model/catenary.hpp).
#include "cablerobot/model/catenary.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <string>

#include "cablerobot/base/format.hpp"

namespace cablerobot {
namespace {

// asinh(x) / x, with its series where the quotient loses digits.
double asinhc(double x) {
  if (std::abs(x) < 1e-3) {
    const double x2 = x * x;
    return 1.0 + x2 * (-1.0 / 6.0 + x2 * (3.0 / 40.0 - x2 * (5.0 / 112.0)));
  }
  return std::asinh(x) / x;
}

void require(bool ok, const char* function, const char* name, const char* expected, double got) {
  if (!ok) {
    throw std::invalid_argument(std::string(function) + ": " + name + " must be " + expected +
                                ", got " + format_number(got));
  }
}

void check_cable(const char* function, double L0, double EA, double w, bool inextensible_ok) {
  require(std::isfinite(L0) && L0 > 0.0, function, "unstrained_length", "finite and > 0 m", L0);
  if (inextensible_ok) {
    require(EA > 0.0, function, "axial_stiffness", "> 0 N (+inf: inextensible)", EA);
  } else {
    require(std::isfinite(EA) && EA > 0.0, function, "axial_stiffness", "finite and > 0 N", EA);
  }
  require(std::isfinite(w) && w >= 0.0, function, "weight_per_length", "finite and >= 0 N/m", w);
}

Eigen::Vector2d spans(double H, double Va, double L0, double EA, double w, Eigen::Matrix2d* J) {
  const double Vb = Va + w * L0;
  const double Ta = std::hypot(H, Va), Tb = std::hypot(H, Vb);
  const double S = Ta + Tb, P = Ta * Tb, sigma = Va + Vb;
  double D1, D2;  // the asinh and V/T differences divided by w
  if (Va * Vb >= 0.0) {
    const double den = Vb * Ta + Va * Tb;
    const double k = den == 0.0 ? 1.0 / H : sigma / den;
    D1 = L0 * k * asinhc(w * L0 * k);
    D2 = H * H * L0 * k / P;
  } else {  // Va < 0 < Vb, so w L0 > |Va| + ...: the differences do not cancel
    D1 = (std::asinh(Vb / H) - std::asinh(Va / H)) / w;
    D2 = (Vb / Tb - Va / Ta) / w;
  }
  const double D3 = -L0 * sigma / (S * P);
  const double D4 = L0 * sigma / S;
  if (J != nullptr) {
    (*J)(0, 0) = L0 / EA + D1 - D2;
    (*J)(0, 1) = H * D3;
    (*J)(1, 0) = H * D3;
    (*J)(1, 1) = L0 / EA + D2;
  }
  return {H * L0 / EA + H * D1, (Va * L0 + 0.5 * w * L0 * L0) / EA + D4};
}

}  // namespace

Eigen::Vector2d catenary_spans(double H, double V_start, double unstrained_length,
                               double axial_stiffness, double weight_per_length,
                               Eigen::Matrix2d* jacobian) {
  constexpr const char* fn = "catenary_spans";
  require(std::isfinite(H) && H > 0.0, fn, "H", "finite and > 0 N", H);
  require(std::isfinite(V_start), fn, "V_start", "finite", V_start);
  check_cable(fn, unstrained_length, axial_stiffness, weight_per_length, true);
  return spans(H, V_start, unstrained_length, axial_stiffness, weight_per_length, jacobian);
}

CatenaryResult elastic_catenary(double horizontal_span, double vertical_span,
                                double unstrained_length, double axial_stiffness,
                                double weight_per_length) {
  constexpr const char* fn = "elastic_catenary";
  const double l = horizontal_span, h = vertical_span, L0 = unstrained_length;
  const double EA = axial_stiffness, w = weight_per_length;
  require(std::isfinite(l) && l > 0.0, fn, "horizontal_span",
          "finite and > 0 m (a vertical cable is not handled)", l);
  require(std::isfinite(h), fn, "vertical_span", "finite", h);
  check_cable(fn, L0, EA, w, false);
  const double chord = std::hypot(l, h);
  if (w == 0.0 && !(L0 < chord)) {
    throw CatenaryError("elastic_catenary: a massless cable of unstrained length " +
                        format_number(L0) + " m is slack over the chord " + format_number(chord) +
                        " m (no equilibrium)");
  }
  // Initial guess: the massless spring along the chord, or Peyrot's for a slack cable.
  double H, Va;
  const double T0 = EA * (chord / L0 - 1.0);
  if (T0 >= w * L0) {
    H = T0 * l / chord;
  } else {
    const double lambda =
        L0 * L0 <= chord * chord ? 0.2 : std::sqrt(3.0 * ((L0 * L0 - h * h) / (l * l) - 1.0));
    H = std::max(w * l / (2.0 * lambda), T0 * l / chord);
  }
  Va = H * h / l - 0.5 * w * L0;

  const Eigen::Vector2d target(l, h);
  const double tol = 1e-12 * (l + std::abs(h) + L0);
  Eigen::Matrix2d J;
  Eigen::Vector2d r = spans(H, Va, L0, EA, w, &J) - target;
  double norm = r.norm();
  int it = 0;
  for (; it < 100 && norm > tol; ++it) {
    const Eigen::Vector2d step = -J.partialPivLu().solve(r);
    double alpha = 1.0;
    bool accepted = false;
    for (int halving = 0; halving < 60; ++halving, alpha *= 0.5) {
      const double Hn = H + alpha * step(0), Vn = Va + alpha * step(1);
      if (!(Hn > 0.0)) continue;
      Eigen::Matrix2d Jn;
      const Eigen::Vector2d rn = spans(Hn, Vn, L0, EA, w, &Jn) - target;
      if (rn.norm() < norm) {
        H = Hn;
        Va = Vn;
        r = rn;
        J = Jn;
        norm = rn.norm();
        accepted = true;
        break;
      }
    }
    if (!accepted) break;
  }
  if (!(norm <= tol)) {
    throw CatenaryError(
        "elastic_catenary: Newton did not converge (residual " + format_number(norm) + " m after " +
        std::to_string(it) + " iterations, tolerance " + format_number(tol) + " m) for spans " +
        format_number(l) + ", " + format_number(h) + " m, L0 " + format_number(L0) + " m");
  }
  CatenaryResult result;
  result.H = H;
  result.V_start = Va;
  result.V_end = Va + w * L0;
  result.T_start = std::hypot(H, result.V_start);
  result.T_end = std::hypot(H, result.V_end);
  result.jacobian = J;
  result.stiffness = J.inverse();
  result.iterations = it;
  result.residual = norm;
  return result;
}

}  // namespace cablerobot
