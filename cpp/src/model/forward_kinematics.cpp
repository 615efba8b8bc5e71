// Forward kinematics by Levenberg-Marquardt (docs/forward-kinematics.md).
#include "cablerobot/model/forward_kinematics.hpp"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Attempt {
  VectorXd X;
  double residual = std::numeric_limits<double>::infinity();
  int iterations = 0;
};

// Levenberg-Marquardt with Nielsen's damping update on 1/2 |l(X) - l_m|^2.
Attempt solve_from(const Robot& robot, ModelEvaluation& ev, const VectorXd& lengths,
                   const VectorXd& start, const ForwardKinematicsOptions& options) {
  const Eigen::Index n = robot.num_coordinates();
  const VectorXd zero = VectorXd::Zero(n);
  Attempt a;
  a.X = start;
  auto residual_at = [&](const VectorXd& X, VectorXd& r) -> bool {
    try {
      robot.evaluate(X, zero, 0.0, ev);
    } catch (const std::runtime_error&) {
      return false;  // a zero-length segment: not a usable pose
    }
    r = ev.lengths - lengths;
    return r.allFinite();
  };
  VectorXd r, r_new, step, X_new;
  if (!residual_at(a.X, r)) return a;
  MatrixXd J = ev.L, JtJ(n, n), A(n, n);
  VectorXd g(n);
  double cost = 0.5 * r.squaredNorm();
  double mu = -1.0, nu = 2.0;
  for (int it = 0; it < options.max_iterations; ++it) {
    a.iterations = it;
    a.residual = r.cwiseAbs().maxCoeff();
    if (a.residual <= options.tolerance) return a;
    JtJ.noalias() = J.transpose() * J;
    g.noalias() = J.transpose() * r;
    if (mu < 0.0) mu = 1e-6 * JtJ.diagonal().maxCoeff();
    bool accepted = false;
    for (int inner = 0; inner < 60 && !accepted; ++inner) {
      A = JtJ;
      A.diagonal().array() += mu * (1.0 + JtJ.diagonal().array());
      const Eigen::LDLT<MatrixXd> ldlt(A);
      step = -ldlt.solve(g);
      X_new = a.X + step;
      if (residual_at(X_new, r_new)) {
        const double cost_new = 0.5 * r_new.squaredNorm();
        const double predicted = -(step.dot(g) + 0.5 * step.dot(JtJ * step));
        const double rho = predicted > 0.0 ? (cost - cost_new) / predicted : -1.0;
        if (cost_new < cost || (cost_new == cost && rho >= 0.0)) {
          a.X = X_new;
          r = r_new;
          J = ev.L;
          cost = cost_new;
          mu *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
          nu = 2.0;
          accepted = true;
          break;
        }
      }
      mu *= nu;
      nu *= 2.0;
    }
    if (!accepted) break;  // no step reduces the cost: a (local) minimum
    if (step.norm() <= 1e-15 * (1.0 + a.X.norm())) break;
  }
  a.residual = r.cwiseAbs().maxCoeff();
  return a;
}

}  // namespace

ForwardKinematicsResult forward_kinematics(const Robot& robot,
                                           const Eigen::Ref<const VectorXd>& lengths,
                                           const Eigen::Ref<const VectorXd>& guess,
                                           const ForwardKinematicsOptions& options) {
  const char* fn = "forward_kinematics fails: ";
  const Eigen::Index n = robot.num_coordinates(), m = robot.num_cables();
  if (lengths.size() != m) {
    throw std::invalid_argument(std::string(fn) + "lengths has size " +
                                std::to_string(lengths.size()) + ", expected " + std::to_string(m));
  }
  if (guess.size() != n) {
    throw std::invalid_argument(std::string(fn) + "guess has size " + std::to_string(guess.size()) +
                                ", expected " + std::to_string(n));
  }
  for (Eigen::Index k = 0; k < m; ++k) {
    if (!(std::isfinite(lengths[k]) && lengths[k] > 0.0)) {
      throw std::invalid_argument(std::string(fn) + "lengths[" + std::to_string(k) +
                                  "] must be a positive length, got " + std::to_string(lengths[k]));
    }
  }
  if (!guess.allFinite()) throw std::invalid_argument(std::string(fn) + "guess is not finite");
  if (options.max_iterations < 1 || options.max_iterations > 100000 || options.starts < 1 ||
      options.starts > 100000 || !(options.tolerance > 0.0) ||
      !(options.start_spread_position >= 0.0) || !(options.start_spread_angle >= 0.0)) {
    throw std::invalid_argument(std::string(fn) +
                                "options: expected 1 <= max_iterations, starts <= 100000, "
                                "tolerance > 0 and spreads >= 0");
  }
  ModelEvaluation ev = robot.make_workspace();
  const VectorXd measured = lengths;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ForwardKinematicsResult best;
  best.residual = std::numeric_limits<double>::infinity();
  best.X = guess;
  for (int s = 0; s < options.starts; ++s) {
    VectorXd start = guess;
    if (s > 0) {
      for (Eigen::Index i = 0; i < n; ++i) {
        start[i] +=
            (i % 6 < 3 ? options.start_spread_position : options.start_spread_angle) * u(rng);
      }
    }
    const Attempt a = solve_from(robot, ev, measured, start, options);
    if (a.residual < best.residual) {
      best.X = a.X;
      best.residual = a.residual;
      best.iterations = a.iterations;
      best.start = s;
    }
    if (best.residual <= options.tolerance) break;
  }
  best.converged = best.residual <= options.tolerance;
  // Conditioning of L at the solution: how much a length error moves the pose.
  try {
    const MatrixXd L = robot.cable_jacobian(best.X);
    const Eigen::JacobiSVD<MatrixXd> svd(L);
    const VectorXd& sv = svd.singularValues();
    const double smallest = m >= n ? sv[sv.size() - 1] : 0.0;
    best.condition = smallest > 0.0 ? sv[0] / smallest : std::numeric_limits<double>::infinity();
  } catch (const std::runtime_error&) {
    best.condition = std::numeric_limits<double>::infinity();
  }
  return best;
}

}  // namespace cablerobot
