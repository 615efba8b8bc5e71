// Workspace and capacity maps (docs/workspace.md).
#include "cablerobot/analysis/workspace.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "cablerobot/base/format.hpp"
#include "cablerobot/model/cable_geometry.hpp"

namespace cablerobot {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using Vector6d = Eigen::Matrix<double, 6, 1>;

constexpr int kMaxBoxDirections = 12;  // 2^(12 + 1) vertices at most

struct Vertex {
  Vector6d acceleration;
  Vector6d wrench;
};

// Everything one thread needs, allocated once.
struct Worker {
  ModelEvaluation ev0, ev1;
  VectorXd w, T, dD, dMa;
  MatrixXd dM, L_free;
  TensionDistributor closure;
  std::vector<Eigen::Vector3d> points;
};

}  // namespace

WorkspaceResult analyse_workspace(const Robot& robot, const Eigen::Ref<const MatrixXd>& poses,
                                  const WrenchSet& wrenches, const WorkspaceOptions& options) {
  const char* fn = "analyse_workspace fails: ";
  const Index n = robot.num_coordinates(), m = robot.num_cables();
  const Index nf = robot.num_free_coordinates();
  if (poses.cols() != n) {
    throw std::invalid_argument(std::string(fn) + "poses has " + std::to_string(poses.cols()) +
                                " columns, expected " + std::to_string(n) + " (the coordinates)");
  }
  if (!poses.allFinite()) throw std::invalid_argument(std::string(fn) + "poses are not finite");
  if (!(std::isfinite(wrenches.payload_min) && wrenches.payload_min >= 0.0 &&
        std::isfinite(wrenches.payload_max) && wrenches.payload_max >= wrenches.payload_min)) {
    throw std::invalid_argument(
        std::string(fn) + "expected 0 <= payload_min <= payload_max (kg), got " +
        std::to_string(wrenches.payload_min) + " and " + std::to_string(wrenches.payload_max));
  }
  const int body = wrenches.body < 0 ? robot.description().payload.body : wrenches.body;
  if (body >= robot.num_bodies()) {
    throw std::invalid_argument(std::string(fn) + "body " + std::to_string(body) + " out of range");
  }
  if (!(wrenches.acceleration_box.allFinite() && wrenches.wrench_box.allFinite() &&
        wrenches.acceleration_box.minCoeff() >= 0.0 && wrenches.wrench_box.minCoeff() >= 0.0)) {
    throw std::invalid_argument(std::string(fn) + "the boxes must be finite half-widths >= 0");
  }
  // Each option on its own, naming what came: the search limit at most the magnitude a robot
  // file may hold (1e6 kg; 1e308 overflowed inside the tension distribution).
  constexpr double kMaxCapacity = 1e6;
  if (!(options.capacity_max > 0.0 && options.capacity_max <= kMaxCapacity)) {
    throw std::invalid_argument(
        std::string(fn) + "options.capacity_max: expected a mass > 0 and <= " +
        format_number(kMaxCapacity) + " kg, got " + format_number(options.capacity_max));
  }
  if (!(options.capacity_tolerance > 0.0 && std::isfinite(options.capacity_tolerance))) {
    throw std::invalid_argument(std::string(fn) +
                                "options.capacity_tolerance: expected a finite mass > 0 kg, got " +
                                format_number(options.capacity_tolerance));
  }
  if (!(options.threads >= 0 && options.threads <= 256)) {
    throw std::invalid_argument(std::string(fn) +
                                "options.threads: expected an integer from 0 (every CPU) to 256, "
                                "got " +
                                std::to_string(options.threads));
  }
  if (m < nf) {
    throw std::invalid_argument(std::string(fn) + "the robot has " + std::to_string(m) +
                                " cables for " + std::to_string(nf) +
                                " free coordinates: no pose can be wrench-feasible");
  }
  // The vertices of the acceleration and wrench boxes (the payload is handled separately).
  std::vector<int> directions;
  for (int i = 0; i < 12; ++i) {
    if ((i < 6 ? wrenches.acceleration_box[i] : wrenches.wrench_box[i - 6]) > 0.0) {
      directions.push_back(i);
    }
  }
  if (static_cast<int>(directions.size()) > kMaxBoxDirections) {
    throw std::invalid_argument(std::string(fn) + "at most " + std::to_string(kMaxBoxDirections) +
                                " box directions");
  }
  std::vector<Vertex> vertices;
  for (int mask = 0; mask < (1 << directions.size()); ++mask) {
    Vertex v{Vector6d::Zero(), Vector6d::Zero()};
    for (std::size_t k = 0; k < directions.size(); ++k) {
      const int i = directions[k];
      const double sign = (mask >> k) & 1 ? 1.0 : -1.0;
      if (i < 6) {
        v.acceleration[i] = sign * wrenches.acceleration_box[i];
      } else {
        v.wrench[i - 6] = sign * wrenches.wrench_box[i - 6];
      }
    }
    vertices.push_back(v);
  }
  const bool payload_range = wrenches.payload_max > wrenches.payload_min;

  const Index N = poses.rows();
  WorkspaceResult result;
  result.wrench_feasible = Eigen::VectorXi::Zero(N);
  result.wrench_closure = Eigen::VectorXi::Zero(N);
  result.interference_free = Eigen::VectorXi::Zero(N);
  result.valid = Eigen::VectorXi::Zero(N);
  result.capacity = VectorXd::Constant(N, std::numeric_limits<double>::quiet_NaN());
  result.min_cable_distance = VectorXd::Constant(N, std::numeric_limits<double>::infinity());
  result.binding_cable = Eigen::VectorXi::Constant(N, -1);
  result.vertices = static_cast<int>(vertices.size()) * (payload_range ? 2 : 1);

  const CableInterference interference(robot.description());
  const std::vector<int>& free = robot.free_coordinates();
  const double d_min = robot.description().limits.min_cable_distance;

  std::atomic<Index> next{0};
  std::atomic<bool> stop{false};
  std::exception_ptr failure;
  std::mutex failure_mutex;

  auto work = [&]() {
    Worker wk{robot.make_workspace(),
              robot.make_workspace(),
              VectorXd(n),
              VectorXd(m),
              VectorXd(n),
              VectorXd(n),
              MatrixXd(n, n),
              MatrixXd(m, nf),
              m > nf ? TensionDistributor(static_cast<int>(m), static_cast<int>(nf))
                     : TensionDistributor(),
              std::vector<Eigen::Vector3d>(static_cast<std::size_t>(interference.num_points()))};
    const VectorXd zero = VectorXd::Zero(n);
    const VectorXd closure_lower = VectorXd::Ones(m);
    const VectorXd closure_upper = VectorXd::Constant(m, std::numeric_limits<double>::infinity());
    const VectorXd closure_weights = VectorXd::Ones(m);
    const VectorXd closure_zero = VectorXd::Zero(nf);
    // All box vertices at payload p feasible? Sets `cable` to a violated bound's cable.
    auto feasible_at = [&](double p, int& cable) {
      for (const Vertex& v : vertices) {
        // L^T T = f - M(p) a - D(p), M and D affine in p.
        wk.w = -wk.ev0.D - p * wk.dD;
        if (v.acceleration.squaredNorm() > 0.0) {
          wk.dMa.noalias() = wk.ev0.M.middleCols<6>(6 * body) * v.acceleration;
          wk.w -= wk.dMa;
          wk.dMa.noalias() = wk.dM.middleCols<6>(6 * body) * v.acceleration;
          wk.w -= p * wk.dMa;
        }
        wk.w.segment<6>(6 * body) += v.wrench;
        const TensionStatus s = robot.distribute_tensions(wk.ev0, wk.w, options.method, wk.T);
        if (!s.feasible) {
          cable = s.cable;
          return false;
        }
      }
      return true;
    };
    while (!stop.load(std::memory_order_relaxed)) {
      const Index i = next.fetch_add(1);
      if (i >= N) break;
      if (options.cancel != nullptr && options.cancel->load(std::memory_order_relaxed)) {
        stop = true;
        break;
      }
      try {
        const VectorXd X = poses.row(i).transpose();
        waypoint_positions(robot.description(), X, wk.points);
        const CableClearance clearance = interference.closest(wk.points);
        result.min_cable_distance[i] = clearance.distance;
        result.interference_free[i] = clearance.distance >= d_min ? 1 : 0;
        try {
          robot.evaluate(X, zero, 0.0, wk.ev0);
          robot.evaluate(X, zero, 1.0, wk.ev1);
        } catch (const std::runtime_error&) {
          continue;  // a zero-length segment: not a pose of the robot (valid = 0)
        }
        wk.dD = wk.ev1.D - wk.ev0.D;
        wk.dM = wk.ev1.M - wk.ev0.M;
        int cable = -1;
        bool ok = false;
        try {
          ok = feasible_at(wrenches.payload_min, cable) &&
               (!payload_range || feasible_at(wrenches.payload_max, cable));
        } catch (const std::runtime_error&) {
          continue;  // L singular at this pose (valid = 0)
        }
        result.valid[i] = 1;
        result.wrench_feasible[i] = ok ? 1 : 0;
        if (m > nf) {
          for (Index j = 0; j < nf; ++j) wk.L_free.col(j) = wk.ev0.L.col(free[j]);
          const TensionStatus closure =
              wk.closure.solve(TensionMethod::qp, wk.L_free, closure_zero, closure_lower,
                               closure_upper, closure_lower, closure_weights, wk.T);
          result.wrench_closure[i] = closure.feasible ? 1 : 0;
        }
        if (options.capacity) {
          int binding = -1;
          double capacity = 0.0;
          if (!feasible_at(0.0, binding)) {
            capacity = 0.0;
          } else if (feasible_at(options.capacity_max, binding)) {
            capacity = options.capacity_max;
            binding = -1;
          } else {
            // Feasible payloads form an interval containing 0: bisect its end.
            double lo = 0.0, hi = options.capacity_max;
            feasible_at(hi, binding);
            while (hi - lo > options.capacity_tolerance) {
              const double mid = 0.5 * (lo + hi);
              int c = -1;
              if (feasible_at(mid, c)) {
                lo = mid;
              } else {
                hi = mid;
                binding = c;
              }
            }
            capacity = lo;
          }
          result.capacity[i] = capacity;
          result.binding_cable[i] = binding;
        }
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        stop = true;
      }
    }
  };
  int threads = options.threads > 0
                    ? options.threads
                    : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = static_cast<int>(std::min<Index>(threads, std::max<Index>(N, 1)));
  if (threads <= 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }
  if (failure) std::rethrow_exception(failure);
  if (options.cancel != nullptr && options.cancel->load()) {
    throw WorkspaceCancelled("analyse_workspace: cancelled");
  }
  return result;
}

}  // namespace cablerobot
