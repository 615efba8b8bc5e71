// Workspace and capacity maps (docs/workspace.md): for many poses of a robot, is it
// wrench-feasible for a wrench set, wrench-closure, interference-free, and what static payload
// can it hold. Parallel over poses (one model workspace per thread), cancellable.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>

#include "cablerobot/model/robot.hpp"

namespace cablerobot {

/// The wrenches the cables must produce at a pose: gravity (bodies and a payload of every
/// mass in [payload_min, payload_max] at the payload attachment) plus, optionally, every
/// acceleration of `body` in the box |X''_i| <= acceleration_box[i] and every external
/// generalised force on `body` in the box |f_i| <= wrench_box[i] (i over the body's six
/// coordinates [x, y, z, psi, theta, phi]; N and N m). The set is a polytope: a pose is
/// wrench-feasible iff every vertex is.
struct WrenchSet {
  double payload_min = 0.0;  ///< [kg]
  double payload_max = 0.0;  ///< [kg]
  int body = -1;             ///< the body the boxes act on (-1: the payload body)
  Eigen::Matrix<double, 6, 1> acceleration_box = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> wrench_box = Eigen::Matrix<double, 6, 1>::Zero();
};

struct WorkspaceOptions {
  TensionMethod method = TensionMethod::qp;  ///< the qp is exact; closed_form may miss poses
  bool capacity = true;                      ///< compute the static payload capacity
  double capacity_max = 1000.0;              ///< [kg] the search stops there
  double capacity_tolerance = 1e-3;          ///< [kg] bisection tolerance
  int threads = 0;                           ///< 0: std::thread::hardware_concurrency()
  /// Set to true (from another thread) to stop early: analyse_workspace then throws
  /// WorkspaceCancelled within one pose per thread.
  const std::atomic<bool>* cancel = nullptr;
};

/// Per pose (N of them), as arrays.
struct WorkspaceResult {
  Eigen::VectorXi wrench_feasible;    ///< 1 if every vertex of the wrench set is feasible
  Eigen::VectorXi wrench_closure;     ///< 1 if the cables alone can produce every wrench
  Eigen::VectorXi interference_free;  ///< 1 if no two cable segments are closer than d_min
  Eigen::VectorXi
      valid;  ///< 0 where the model cannot be evaluated (zero-length segment, singular L)
  /// Static payload capacity [kg]: the largest p <= capacity_max with the set for payloads
  /// [0, p] (and the boxes) feasible; 0 where not even p = 0 is; NaN if not computed.
  Eigen::VectorXd capacity;
  Eigen::VectorXd min_cable_distance;  ///< [m]
  Eigen::VectorXi binding_cable;       ///< the cable whose bound limits the capacity (-1: none)
  int vertices = 0;                    ///< of the wrench set
};

class WorkspaceCancelled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Analyses every row of `poses` (N x n, n the robot's coordinates).
/// @throws std::invalid_argument for bad sizes or options (the message names them),
///         WorkspaceCancelled if `cancel` was set.
WorkspaceResult analyse_workspace(const Robot& robot,
                                  const Eigen::Ref<const Eigen::MatrixXd>& poses,
                                  const WrenchSet& wrenches, const WorkspaceOptions& options = {});

}  // namespace cablerobot
