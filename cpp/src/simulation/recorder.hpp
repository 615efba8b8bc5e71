// The records of a run, filled sample by sample (recorder.cpp). Internal to the simulation
// layer.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "cablerobot/model/cable_geometry.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/simulation/constraints.hpp"
#include "cablerobot/simulation/simulator.hpp"

namespace cablerobot::simulator_detail {

using Eigen::VectorXd;

// The records of a run, filled sample by sample.
class Recorder {
 public:
  Recorder(const Robot& robot, const Constraints& constraints, int capacity);

  // Records sample `row` at (t, x) with torques tau; the plant's model must be evaluated at
  // x in `plant`. Returns true if the sample breaks an active constraint (the first one is
  // kept).
  bool record(int row, double t, const VectorXd& x, const DesiredMotion& desired,
              const VectorXd& tau, const VectorXd& clipping, ModelEvaluation& plant);

  // The clipping of saturating motors at sample `row` and its summary.
  void record_clipping(int row, double t, const VectorXd& clipping);

  void finish();

  SimulationResult result;
  int rows = 0;

 private:
  // Calls f(array, columns) for every per-sample array of the result (one row per sample), so
  // that sizing them at the start and trimming them at the end cannot disagree.
  template <class F>
  void for_each_record(SimulationResult& r, F&& f) const {
    f(r.t, 1);
    f(r.X, n_);
    f(r.Xd, n_);
    f(r.X_desired, n_);
    f(r.torques, m_);
    f(r.torque_clipping, m_);
    f(r.tensions, m_);
    f(r.motor_speeds, m_);
    f(r.torque_margin, m_);
    f(r.min_tension, 1);
    f(r.min_tension_cable, 1);
    f(r.min_cable_distance, 1);
    f(r.cable_pair, 2);
    f(r.position_error, 1);
  }

  const Robot& robot_;
  ConstraintMonitor monitor_;
  int n_, m_;
  CableInterference interference_;
  std::vector<Eigen::Vector3d> points_;
  VectorXd speeds_, tensions_, limits_, acceleration_;  // per-sample scratch
};

}  // namespace cablerobot::simulator_detail
