#include "cablerobot/realtime/plant.hpp"

#include <time.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "cablerobot/realtime/protocol.hpp"
#include "cablerobot/simulation/csv.hpp"
#include "cablerobot/simulation/cvode_integrator.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/simulation/stepper.hpp"

namespace cablerobot::realtime {

namespace {

double monotonic_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

void sleep_until(double t) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t);
  ts.tv_nsec = static_cast<long>((t - std::floor(t)) * 1e9);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

PlantResult run_plant(const Robot& robot, const Trajectory& trajectory,
                      const PlantSettings& settings, UdpSocket& socket, const Endpoint& controller,
                      const std::atomic<bool>& stop) {
  if (!(settings.rate > 0.0) || !std::isfinite(settings.rate))
    throw std::invalid_argument("run_plant fails: rate must be > 0 Hz");
  if (!(settings.duration > 0.0) || !std::isfinite(settings.duration) ||
      settings.duration * settings.rate > 1e8)
    throw std::invalid_argument("run_plant fails: duration must be > 0 s and at most 1e8 periods");
  if (!(settings.payload >= 0.0) || !std::isfinite(settings.payload))
    throw std::invalid_argument("run_plant fails: payload must be a finite mass >= 0 kg");
  if (!(settings.reply_timeout >= 0.0))
    throw std::invalid_argument("run_plant fails: reply_timeout must be >= 0 s");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const double h = 1.0 / settings.rate;
  if (!(settings.reply_wait >= 0.0) || !std::isfinite(settings.reply_wait))
    throw std::invalid_argument("run_plant fails: reply_wait must be >= 0 s");
  const double reply_timeout = settings.reply_timeout > 0.0 ? settings.reply_timeout : 0.9 * h;
  const double reply_wait = std::max(reply_timeout, settings.reply_wait);
  const long periods = static_cast<long>(std::floor(settings.duration * settings.rate + 1e-9));
  const sockaddr_in to = UdpSocket::address(controller);

  PlantResult r;
  r.t.resize(periods + 1);
  r.X.resize(periods + 1, n);
  r.X_desired.resize(periods + 1, n);
  r.torques.resize(periods + 1, m);
  r.position_error.resize(periods + 1);

  HeldTorquePlant plant(robot, settings.payload);
  CvodeOptions options;
  options.rtol = settings.rtol;
  options.atol = settings.atol;
  options.atol_per_state.resize(2 * n);  // as the simulator: velocities atol / 1 ms
  options.atol_per_state.head(n).setConstant(settings.atol);
  options.atol_per_state.tail(n).setConstant(settings.atol_velocity > 0.0 ? settings.atol_velocity
                                                                          : settings.atol / 1e-3);
  options.context = "run_plant";
  CvodeIntegrator integrator(plant, options);
  Eigen::VectorXd Xd(n), Vd(n), Ad(n), x(2 * n), tau_in(m);
  trajectory.evaluate(0.0, Xd, Vd, Ad);
  x << Xd, Vd;
  const int ee = 6 * robot.description().end_effector;

  MessageBuffer out, in;
  MessageHeader header;
  const double wall_start = monotonic_s();
  long k = 0;
  for (; k <= periods; ++k) {
    const double t = k * h;
    const bool last = k == periods || stop.load();
    const std::uint32_t sequence = static_cast<std::uint32_t>(k + 1);
    const std::size_t length =
        encode_message(kStateMagic, sequence, t, last ? kStateFinal : 0, x, out);
    socket.send_to(out.data(), length, to);
    // The torques answering this state (older answers are skipped).
    const double sent = monotonic_s();
    const double give_up = sent + reply_wait;
    bool answered = false;
    while (!answered) {
      const double left = give_up - monotonic_s();
      if (left <= 0.0) break;
      const long got = socket.receive(in.data(), in.size(), left, nullptr);
      if (got < 0) continue;
      if (decode_message(in.data(), static_cast<std::size_t>(got), kTorqueMagic, m, header,
                         tau_in) != DecodeStatus::kOk) {
        ++r.malformed;
        continue;
      }
      if (header.flags & kTorqueSafeStop) r.controller_stopped = true;
      if (header.sequence != sequence && !(header.flags & kTorqueSafeStop)) {
        ++r.stale_replies;
        continue;
      }
      answered = true;
      if (monotonic_s() > sent + reply_timeout) ++r.late_replies;
      plant.tau = tau_in;
      if (header.flags & kTorqueGainHeld) ++r.gain_held_replies;
    }
    if (!answered) ++r.missed_replies;

    trajectory.evaluate(t, Xd, Vd, Ad);
    r.t(k) = t;
    r.X.row(k) = x.head(n).transpose();
    r.X_desired.row(k) = Xd.transpose();
    r.torques.row(k) = plant.tau.transpose();
    r.position_error(k) = (x.segment<3>(ee) - Xd.segment<3>(ee)).norm();
    if (r.position_error(k) > r.max_position_error) {
      r.max_position_error = r.position_error(k);
      r.max_position_error_time = t;
    }
    ++r.steps;
    if (last || r.controller_stopped) break;

    integrator.restart(t, x);  // the held torques jump at t
    x = integrator.advance(t + h, t + h);
    if (settings.real_time) {
      const double next = wall_start + (k + 1) * h;
      if (monotonic_s() > next)
        ++r.overruns;
      else
        sleep_until(next);
    }
  }
  const long rows = std::min(k + 1, periods + 1);
  r.t.conservativeResize(rows);
  r.X.conservativeResize(rows, n);
  r.X_desired.conservativeResize(rows, n);
  r.torques.conservativeResize(rows, m);
  r.position_error.conservativeResize(rows);
  return r;
}

void write_plant_csv(const Robot& robot, const PlantResult& r, const std::string& path) {
  // The column names of the simulator's sample table (one naming of the samples), for the
  // columns a plant records: t, X[...], X_desired[...], torque[...], position_error; written
  // by the one CSV writer (simulation/csv.hpp: RFC 4180, 17 digits, atomic).
  std::vector<std::string> columns;
  for (const std::string& name : sample_column_names(robot)) {
    const auto starts = [&](const char* prefix) { return name.rfind(prefix, 0) == 0; };
    if (name == "t" || starts("X[") || starts("X_desired[") || starts("torque[") ||
        name == "position_error")
      columns.push_back(name);
  }
  const Eigen::Index n = r.X.cols(), m = r.torques.cols();
  Eigen::MatrixXd table(r.t.size(), 2 + 2 * n + m);
  table.col(0) = r.t;
  table.middleCols(1, n) = r.X;
  table.middleCols(1 + n, n) = r.X_desired;
  table.middleCols(1 + 2 * n, m) = r.torques;
  table.col(1 + 2 * n + m) = r.position_error;
  write_csv_table(path, columns, table);
}

}  // namespace cablerobot::realtime
