// Tension distribution within bounds (docs/tension-distribution.md).
//
// With m cables and n coordinates the tensions T (m) that produce a generalised wrench w (n)
// solve L^T T = w. For m = n the solution is unique; for m > n there is an (m - n)-dimensional
// family, and a distribution picks one member within the bounds T_min <= T <= T_max:
//
//   nearest      T = T_ref + pinv_W(L^T) (w - L^T T_ref): the member closest to T_ref in the
//                W-norm, bounds ignored (the project's behaviour before bounded distributions;
//                a tension outside the bounds is reported through the status, not fixed).
//   closed_form  Pott's improved closed form (A. Pott, "An improved force distribution
//                algorithm for over-constrained cable-driven parallel robots", Computational
//                Kinematics 2014): `nearest` around the middle of the bounds; while a tension
//                leaves its bounds, the worst one is fixed at the bound it crosses and the rest
//                are recomputed. Fast and continuous, but may give up where the QP succeeds.
//   qp           min 1/2 (T - T_ref)^T W (T - T_ref) s.t. L^T T = w, T_min <= T <= T_max, by
//                the dual active-set method of Goldfarb and Idnani (Math. Prog. 27, 1983):
//                exact, and it proves infeasibility (no Debian package provides a dense QP
//                solver for C++; see the docs for the choice).
//
// Every solve returns a TensionStatus: feasible, or the cable and the bound that no
// distribution (or, for the closed form, the method) can respect. Nothing here allocates
// after construction.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

namespace cablerobot {

enum class TensionMethod { nearest, closed_form, qp };

/// "nearest", "closed_form", "qp".
const char* tension_method_name(TensionMethod method);
/// Inverse of tension_method_name. @throws std::invalid_argument naming `where` and the
/// accepted names.
TensionMethod parse_tension_method(const std::string& name, const std::string& where);

/// Outcome of a distribution. When `feasible` is false, `cable` is the cable whose bound
/// cannot be respected, `upper` says which bound (T_max or T_min), `bound` its value and
/// `value` the tension the returned distribution gives that cable.
struct TensionStatus {
  bool feasible = true;
  TensionMethod method = TensionMethod::qp;
  int cable = -1;
  bool upper = false;
  double bound = 0.0;
  double value = 0.0;
  /// True if the method proves that no distribution within the bounds exists (the QP, and
  /// every method for m = n); false if only this method failed (the closed form).
  bool proven = false;

  /// "feasible" or e.g. "no tension distribution within the bounds exists: cable 'q3' would
  /// need T = -1.2 N < T_min = 0 N" (names: the cable names, or empty for numbers).
  std::string describe(const std::vector<std::string>& cable_names = {}) const;
};

/// The status of given tensions T against the bounds: feasible, or the worst violation
/// (beyond 1e-12 relative). `proven` is copied into the status (true when T is the unique
/// solution, m = n).
TensionStatus check_tension_bounds(const Eigen::Ref<const Eigen::VectorXd>& T,
                                   const Eigen::Ref<const Eigen::VectorXd>& lower,
                                   const Eigen::Ref<const Eigen::VectorXd>& upper,
                                   TensionMethod method, bool proven);

/// Raised by the strict entry points when no distribution within the bounds is found.
class TensionInfeasibleError : public std::runtime_error {
 public:
  TensionInfeasibleError(const std::string& what, TensionStatus status)
      : std::runtime_error(what), status_(status) {}
  const TensionStatus& status() const { return status_; }

 private:
  TensionStatus status_;
};

/// Workspace and solvers for one size (m cables, n coordinates, m >= n). Not thread-safe:
/// one per thread (Robot keeps one in each ModelEvaluation).
class TensionDistributor {
 public:
  TensionDistributor() = default;
  TensionDistributor(int cables, int coordinates);
  int cables() const { return m_; }
  int coordinates() const { return n_; }

  /// Solves L^T T = w (L: m x n, w: n) with bounds lower <= T <= upper (m each, lower <=
  /// upper, upper may be +inf), reference T_ref and positive weights W (m each) by `method`.
  /// On success T is within the bounds (up to rounding, 1e-12 relative) and L^T T = w. On
  /// failure T holds the `nearest` distribution around `reference` (which may leave the
  /// bounds) and the status names the violated bound. L must have full column rank (the
  /// caller checks its conditioning). @throws std::invalid_argument for bad sizes or bounds.
  TensionStatus solve(TensionMethod method, const Eigen::Ref<const Eigen::MatrixXd>& L,
                      const Eigen::Ref<const Eigen::VectorXd>& w,
                      const Eigen::Ref<const Eigen::VectorXd>& lower,
                      const Eigen::Ref<const Eigen::VectorXd>& upper,
                      const Eigen::Ref<const Eigen::VectorXd>& reference,
                      const Eigen::Ref<const Eigen::VectorXd>& weights,
                      Eigen::Ref<Eigen::VectorXd> T);

 private:
  // T = T0 + W^-1 A^T (A W^-1 A^T)^-1 (w - A T0) over the cables with free_[i] set, the others
  // held at T; A = L^T restricted to the free cables. Returns false if A W^-1 A^T is singular.
  bool nearest_free(const Eigen::Ref<const Eigen::MatrixXd>& L,
                    const Eigen::Ref<const Eigen::VectorXd>& w,
                    const Eigen::Ref<const Eigen::VectorXd>& reference,
                    const Eigen::Ref<const Eigen::VectorXd>& weights,
                    Eigen::Ref<Eigen::VectorXd> T);
  TensionStatus closed_form(const Eigen::Ref<const Eigen::MatrixXd>& L,
                            const Eigen::Ref<const Eigen::VectorXd>& w,
                            const Eigen::Ref<const Eigen::VectorXd>& lower,
                            const Eigen::Ref<const Eigen::VectorXd>& upper,
                            const Eigen::Ref<const Eigen::VectorXd>& weights,
                            Eigen::Ref<Eigen::VectorXd> T);
  TensionStatus goldfarb_idnani(const Eigen::Ref<const Eigen::MatrixXd>& L,
                                const Eigen::Ref<const Eigen::VectorXd>& w,
                                const Eigen::Ref<const Eigen::VectorXd>& lower,
                                const Eigen::Ref<const Eigen::VectorXd>& upper,
                                const Eigen::Ref<const Eigen::VectorXd>& reference,
                                const Eigen::Ref<const Eigen::VectorXd>& weights,
                                Eigen::Ref<Eigen::VectorXd> T);
  bool add_constraint(double& r_norm);
  void delete_constraint(int constraint);

  int m_ = 0, n_ = 0;
  // nearest / closed form
  std::vector<char> free_;
  Eigen::MatrixXd normal_;  // n x n
  Eigen::LLT<Eigen::MatrixXd> normal_llt_;
  Eigen::VectorXd residual_, mid_;
  // Goldfarb-Idnani: J (m x m), R (m x m upper), d, z, r, u, active set, slack.
  Eigen::MatrixXd J_, R_;
  Eigen::VectorXd d_, z_, r_, u_, np_;
  std::vector<int> active_;
  int active_count_ = 0;
};

}  // namespace cablerobot
