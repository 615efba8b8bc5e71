// Irvine's elastic catenary ("Cable Structures", 1981, ch. 2): the end forces of one cable
// with weight hanging between two points in a vertical plane, given its unstrained length
// (docs/model.md, "Pulley kinematics (kernels)"). A pure function: not yet used by Robot,
// the statics or the workspace.
//
// Coordinates: x horizontal from the start towards the end, z vertical up, the start at the
// origin; spans l > 0 (horizontal, m) and h (vertical, m, the end above the start if h > 0).
// Unstrained length L0 > 0 (m), axial stiffness EA > 0 (N), weight per unit unstrained length
// w >= 0 (N/m), Lagrangian coordinate s in [0, L0] from the start.
// The tension the end-side part exerts across the section s has horizontal component H
// (constant, N) and vertical component V(s) = V_a + w s (N); V_a at the start, V_b = V_a + w L0
// at the end (so V_b - V_a = w L0, the cable's weight). T(s) = sqrt(H^2 + V(s)^2).
// The force the cable exerts on its end support is -(H, V_b), on its start support (H, V_a).
// The spans (Irvine, with V measured from the start):
//   l = H L0 / EA + (H / w) [asinh(V_b / H) - asinh(V_a / H)]
//   h = (V_a L0 + w L0^2 / 2) / EA + (1 / w) [T_b - T_a].
// For small w the brackets cancel catastrophically; they are evaluated in cancellation-free
// forms (exact identities), with S = T_a + T_b, P = T_a T_b, k = (V_a + V_b) / (V_b T_a + V_a T_b):
//   (T_b - T_a) / w            = L0 (V_a + V_b) / S
//   (1/T_b - 1/T_a) / w        = -L0 (V_a + V_b) / (S P)
//   (asinh(V_b/H) - asinh(V_a/H)) / w = L0 k asinhc(w L0 k)      (V_a V_b >= 0)
//   (V_b/T_b - V_a/T_a) / w    = H^2 L0 k / P                    (V_a V_b >= 0)
// with asinhc(x) = asinh(x) / x by its series 1 - x^2/6 + 3 x^4/40 - 5 x^6/112 for |x| < 1e-3
// (the series branch; w = 0 is the massless elastic cable exactly). When V_a < 0 < V_b the
// differences do not cancel and are taken directly.
// The Jacobian of the spans with respect to (H, V_a) is analytic and symmetric:
//   dl/dH = L0/EA + D1 - D2,  dl/dV_a = dh/dH = H D3,  dh/dV_a = L0/EA + D2,
// D1, D2, D3 the three w-divided differences above (asinh, V/T, 1/T). Newton on (H, V_a)
// starts from the massless spring (T0 = EA (c / L0 - 1) along the chord c, V_a = T0 h / c -
// w L0 / 2), or for a slack cable from Peyrot's guess H = w l / (2 lambda),
// lambda = sqrt(3 ((L0^2 - h^2) / l^2 - 1)); steps are halved to keep H > 0 and decrease the
// residual. The inverse of the Jacobian is the cable's exact stiffness d(H, V_a)/d(l, h).
#pragma once

#include <Eigen/Core>
#include <stdexcept>

namespace cablerobot {

/// Newton did not converge for the elastic catenary (a pose reached in motion).
class CatenaryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CatenaryResult {
  double H = 0.0;        ///< horizontal tension component, N (> 0)
  double V_start = 0.0;  ///< V_a, vertical tension component at the start, N
  double V_end = 0.0;    ///< V_b = V_a + w L0, N
  double T_start = 0.0;  ///< tension at the start, N
  double T_end = 0.0;    ///< tension at the end, N
  /// d(l, h)/d(H, V_a) at the solution (m/N), symmetric.
  Eigen::Matrix2d jacobian = Eigen::Matrix2d::Zero();
  /// d(H, V_a)/d(l, h) (N/m): the inverse of `jacobian`, the cable's stiffness.
  Eigen::Matrix2d stiffness = Eigen::Matrix2d::Zero();
  int iterations = 0;
  double residual = 0.0;  ///< |spans(H, V_a) - (l, h)|, m
};

/// The spans (l, h) of a cable with end forces (H, V_a) and their Jacobian d(l, h)/d(H, V_a).
/// axial_stiffness may be +inf (an inextensible cable: the L0 / EA terms vanish).
/// std::invalid_argument for H <= 0 or a bad parameter (as for elastic_catenary).
Eigen::Vector2d catenary_spans(double H, double V_start, double unstrained_length,
                               double axial_stiffness, double weight_per_length,
                               Eigen::Matrix2d* jacobian = nullptr);

/// The end forces of an elastic catenary with horizontal span l > 0 and vertical span h.
/// std::invalid_argument naming the argument (non-finite, l <= 0, L0 <= 0, EA <= 0, w < 0);
/// CatenaryError for a massless slack cable (w = 0, L0 >= chord: no equilibrium) or no
/// convergence (the message gives the residual).
CatenaryResult elastic_catenary(double horizontal_span, double vertical_span,
                                double unstrained_length, double axial_stiffness,
                                double weight_per_length);

}  // namespace cablerobot
