// The elastic-cable plant (docs/elastic.md).
#include "cablerobot/simulation/elastic_plant.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "cablerobot/base/format.hpp"
#include "cablerobot/model/encoder_estimate.hpp"
#include "cablerobot/model/stiffness.hpp"
#include "cablerobot/simulation/normal_source.hpp"
#include "cablerobot/simulation/simulation_error.hpp"

namespace cablerobot {
namespace {

using Eigen::Index;

class ElasticPlant final : public OdeSystem {
 public:
  ElasticPlant(const Robot& robot, double payload, Eigen::VectorXd ea, Eigen::VectorXd ca,
               Eigen::VectorXd l0_reference, const ElasticTorqueLaw& torques)
      : robot_(robot),
        payload_(payload),
        n_(robot.num_coordinates()),
        m_(robot.num_cables()),
        ea_(std::move(ea)),
        ca_(std::move(ca)),
        l0ref_(std::move(l0_reference)),
        torques_(torques),
        ev_(robot.make_workspace()),
        taut_(Eigen::VectorXi::Ones(m_)),
        tau_(m_),
        T_(m_),
        e_(m_),
        rhs_(n_),
        llt_(n_) {
    j_.resize(m_);
    cm_.resize(m_);
    for (int k = 0; k < m_; ++k) {
      const Motor& motor = robot.description().cables[static_cast<std::size_t>(k)].motor;
      j_[k] = motor.rotor_inertia;
      cm_[k] = motor.damping;
    }
  }

  int size() const override { return 2 * n_ + 2 * m_; }
  int num_roots() const override { return m_; }

  void roots(double /*t*/, const Eigen::Ref<const Eigen::VectorXd>& y,
             Eigen::Ref<Eigen::VectorXd> g) override {
    // e = l - (l0ref - r beta): the lengths from the kinematics alone.
    robot_.motor_speeds(y.head(n_), y.segment(n_, n_), ev_, e_);  // fills ev_.points
    lengths(y, g);
  }

  void rhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
           Eigen::Ref<Eigen::VectorXd> ydot) override {
    robot_.evaluate(y.head(n_), y.segment(n_, n_), payload_, ev_);
    tensions(y, T_, e_);
    torques_(t, y, tau_);
    rhs_.noalias() = -ev_.L.transpose() * T_;
    rhs_ -= ev_.h + ev_.D;
    llt_.compute(ev_.M);
    if (llt_.info() != Eigen::Success) {
      throw SimulationError("simulate_elastic fails: the mass matrix is singular at t = " +
                            format_number(t, kTimeDigits) + " (gimbal lock?)");
    }
    ydot.head(n_) = y.segment(n_, n_);
    ydot.segment(n_, n_) = llt_.solve(rhs_);
    const auto& r = robot_.drum_radii();
    ydot.segment(2 * n_, m_) = y.segment(2 * n_ + m_, m_);
    ydot.segment(2 * n_ + m_, m_) =
        (tau_ - r.cwiseProduct(T_) - cm_.cwiseProduct(y.segment(2 * n_ + m_, m_)))
            .cwiseQuotient(j_);
  }

  /// T and e at y, with the cables' current modes; requires ev_ evaluated at y.
  void tensions(const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> T,
                Eigen::Ref<Eigen::VectorXd> e) const {
    const auto& r = robot_.drum_radii();
    for (Index k = 0; k < m_; ++k) {
      const double l0 = l0ref_[k] - r[k] * y[2 * n_ + k];
      e[k] = ev_.lengths[k] - l0;
      if (!taut_[k]) {
        T[k] = 0.0;
        continue;
      }
      if (!(l0 > 0.0)) {
        throw SimulationError("simulate_elastic fails: cable " +
                              robot_.description().cables[static_cast<std::size_t>(k)].name +
                              " has no unstretched length left (l0 = " + format_number(l0) +
                              " m: the drum wound it all in)");
      }
      const double rate = ev_.L.row(k).dot(y.segment(n_, n_)) + r[k] * y[2 * n_ + m_ + k];
      T[k] = std::max((ea_[k] * e[k] + ca_[k] * rate) / l0, 0.0);
    }
  }

  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& y) {
    robot_.evaluate(y.head(n_), y.segment(n_, n_), payload_, ev_);
  }
  Eigen::VectorXi& taut() { return taut_; }
  const Eigen::VectorXd& l0_reference() const { return l0ref_; }
  const ModelEvaluation& evaluation() const { return ev_; }

 private:
  void lengths(const Eigen::Ref<const Eigen::VectorXd>& y, Eigen::Ref<Eigen::VectorXd> g) {
    // The cable lengths from the waypoints the kinematics just computed (ev_.points).
    const auto& cables = robot_.description().cables;
    const auto& r = robot_.drum_radii();
    std::size_t p = 0;
    for (Index k = 0; k < m_; ++k) {
      double l = 0.0;
      const std::size_t count = cables[static_cast<std::size_t>(k)].route.size();
      for (std::size_t i = 0; i + 1 < count; ++i)
        l += (ev_.points[p + i + 1] - ev_.points[p + i]).norm();
      p += count;
      g[k] = l - (l0ref_[k] - r[k] * y[2 * n_ + k]);
    }
  }

  const Robot& robot_;
  double payload_;
  int n_, m_;
  Eigen::VectorXd ea_, ca_, l0ref_;
  const ElasticTorqueLaw& torques_;
  ModelEvaluation ev_;
  Eigen::VectorXi taut_;
  Eigen::VectorXd tau_, T_, e_, rhs_, j_, cm_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("simulate_elastic fails: " + message);
}

Eigen::VectorXd per_cable(const Robot& robot, const Eigen::VectorXd& given,
                          const Eigen::VectorXd& from_file, const char* name, bool positive) {
  const Eigen::VectorXd v = given.size() == 0 ? from_file : given;
  require(v.size() == robot.num_cables(), std::string(name) + " has size " +
                                              std::to_string(v.size()) + ", expected " +
                                              std::to_string(robot.num_cables()));
  for (Index k = 0; k < v.size(); ++k) {
    const bool ok = std::isfinite(v[k]) && (positive ? v[k] > 0.0 : v[k] >= 0.0);
    require(ok, std::string(name) + "[" + std::to_string(k) + "] (cable " +
                    robot.description().cables[static_cast<std::size_t>(k)].name + ") is " +
                    format_number(v[k]) +
                    (positive ? " N, expected a positive finite EA (a cable without `ea` in the "
                                "robot file is rigid: give it one)"
                              : " N s, expected a finite number >= 0"));
  }
  return v;
}

// Stops of a run: output samples, gain updates and breakpoints, in time order.
struct StopSchedule {
  double output_dt, gain_period, duration;
  std::vector<double> breakpoints;
  long next_output = 1, next_gain = 1;
  std::size_t next_break = 0;
  double output_time() const { return std::min(next_output * output_dt, duration); }
  double gain_time() const { return gain_period > 0.0 ? next_gain * gain_period : 1e300; }
  double break_time() const {
    return next_break < breakpoints.size() ? breakpoints[next_break] : 1e300;
  }
  double next() const { return std::min({output_time(), gain_time(), break_time(), duration}); }
};

using GainHook = std::function<void(double t, const Eigen::VectorXd& y)>;

// The unstretched lengths at beta = 0 that carry T0 at X0: l0ref = l EA / (EA + T0).
Eigen::VectorXd unstretched_reference(const Robot& robot, const Eigen::VectorXd& X0,
                                      const Eigen::VectorXd& T0, const Eigen::VectorXd& ea) {
  return robot.cable_lengths(X0).cwiseProduct(ea).cwiseQuotient(ea + T0);
}

// What the closed loop's controller sees at (t, y): the state or the encoders' estimate.
struct Measurement {
  const Robot& model;
  int n, m;
  DesiredMotion desired;
  std::unique_ptr<EncoderEstimator> estimator;  // null: the state
  double payload = 0.0;                         // the controller's model's
  ModelEvaluation ev;
  Eigen::VectorXd x, guess, expected, tau_id, expected_rate, T0s, T1s, Xs, Xds, Xdds;
  double expected_time = -1.0;
  const Trajectory* trajectory = nullptr;
  std::vector<double> breakpoints;           // the trajectory's
  static constexpr double kRateStep = 1e-5;  // [s]

  void expected_tensions(const Eigen::VectorXd& X, const Eigen::VectorXd& Xd,
                         const Eigen::VectorXd& Xdd, Eigen::VectorXd& T) {
    model.evaluate(X, Xd, payload, ev);
    model.inverse_dynamics(ev, Xdd, T, tau_id);
  }

  // Encoder noise, drawn per gain update (draw()) and held.
  NormalSource normals{0};
  double noise_angle = 0.0, noise_rate = 0.0;
  Eigen::VectorXd noise, noisy;  // (2m): [angles, rates]

  void draw() {
    if (noise_angle == 0.0 && noise_rate == 0.0) return;
    for (int k = 0; k < m; ++k) noise[k] = noise_angle * normals.next();
    for (int k = 0; k < m; ++k) noise[m + k] = noise_rate * normals.next();
  }

  Measurement(const Robot& model_robot, int coordinates, int cables)
      : model(model_robot),
        n(coordinates),
        m(cables),
        ev(model_robot.make_workspace()),
        x(2 * coordinates),
        guess(coordinates),
        expected(Eigen::VectorXd::Zero(cables)),
        tau_id(cables),
        expected_rate(Eigen::VectorXd::Zero(cables)),
        T0s(cables),
        T1s(cables),
        Xs(coordinates),
        Xds(coordinates),
        Xdds(coordinates),
        noise(Eigen::VectorXd::Zero(2 * cables)),
        noisy(2 * cables) {
    desired.X.resize(n);
    desired.Xd.resize(n);
    desired.Xdd.resize(n);
    desired.t = -1.0;
  }

  void measure(const Eigen::Ref<const Eigen::VectorXd>& y) {
    if (!estimator) {
      x = y.head(2 * n);
      return;
    }
    if (estimator->compensates_stretch() && expected_time != desired.t) {
      // The tensions the model expects: its inverse dynamics of the desired motion, and their
      // rate by a central difference over +-kRateStep (one-sided at the trajectory's ends).
      expected_tensions(desired.X, desired.Xd, desired.Xdd, expected);
      // A breakpoint b (where X'' may jump; evaluate(b) gives the motion before it) is not
      // straddled: the difference stays on the side of desired.t.
      const double t = desired.t;
      double t0 = std::max(t - kRateStep, 0.0);
      double t1 = std::min(t + kRateStep, trajectory->duration());
      for (const double b : breakpoints) {
        if (b == t) {
          t1 = t;
        } else if (b > t0 && b < t) {
          t0 = 0.5 * (b + t);
        } else if (b > t && b < t1) {
          t1 = b;
        }
      }
      trajectory->evaluate(t0, Xs, Xds, Xdds);
      expected_tensions(Xs, Xds, Xdds, T0s);
      trajectory->evaluate(t1, Xs, Xds, Xdds);
      expected_tensions(Xs, Xds, Xdds, T1s);
      if (t1 > t0) {
        expected_rate = (T1s - T0s) / (t1 - t0);
      } else {
        expected_rate.setZero();
      }
      expected_time = desired.t;
    }
    noisy = y.tail(2 * m) + noise;
    estimator->estimate(noisy.head(m), noisy.tail(m), expected, expected_rate, guess, x);
    guess = x.head(n);
  }
};

ElasticResult run_elastic(const Robot& robot, const Eigen::VectorXd& X0, const Eigen::VectorXd& Xd0,
                          const Eigen::VectorXd& T0, const ElasticTorqueLaw& torques,
                          const ElasticSettings& settings, double duration, double gain_period,
                          const GainHook& on_gain, std::vector<double> breakpoints,
                          const Trajectory* trajectory, const Eigen::VectorXd* measured) {
  const int n = robot.num_coordinates(), m = robot.num_cables();
  for (const auto& cable : robot.description().cables) {
    // The plant's lengths and root functions sum straight segments between waypoints: a
    // pulley's wrap (docs/pulleys.md) is not in them, so such a robot is refused, not run wrong.
    require(!cable.has_pulleys(),
            "cable " + cable.name +
                " runs over a pulley, which the elastic plant does not model yet "
                "(point waypoints only; docs/elastic.md)");
  }
  require(X0.size() == n && X0.allFinite(), "X0 must be " + std::to_string(n) + " finite numbers");
  require(Xd0.size() == n && Xd0.allFinite(),
          "Xd0 must be " + std::to_string(n) + " finite numbers");
  require(T0.size() == m && T0.allFinite() && (m == 0 || T0.minCoeff() >= 0.0),
          "T0 must be " + std::to_string(m) + " finite tensions >= 0");
  require(std::isfinite(duration) && duration > 0.0, "duration must be > 0 s");
  require(std::isfinite(settings.output_dt) && settings.output_dt > 0.0, "output_dt must be > 0 s");
  require(std::isfinite(settings.payload) && settings.payload >= 0.0, "payload must be >= 0 kg");
  require(static_cast<bool>(torques), "no torque law");
  const Eigen::VectorXd ea = per_cable(robot, settings.axial_stiffness,
                                       cable_axial_stiffness(robot), "axial_stiffness", true);
  const Eigen::VectorXd ca =
      per_cable(robot, settings.axial_damping, cable_axial_damping(robot), "axial_damping", false);
  for (int k = 0; k < m; ++k) {
    const Cable& cable = robot.description().cables[static_cast<std::size_t>(k)];
    require(cable.motor.rotor_inertia > 0.0,
            "the motor of cable " + cable.name + " has rotor_inertia " +
                format_number(cable.motor.rotor_inertia) +
                " kg m^2; the elastic plant needs a positive inertia");
  }
  const Eigen::VectorXd l0ref = unstretched_reference(robot, X0, T0, ea);

  ElasticPlant plant(robot, settings.payload, ea, ca, l0ref, torques);
  Eigen::VectorXd y0 = Eigen::VectorXd::Zero(2 * n + 2 * m);
  y0.head(n) = X0;
  y0.segment(n, n) = Xd0;
  plant.evaluate(y0);
  Eigen::VectorXd T(m), e(m), tau(m), Xdes(n), Xddes(n), Xdddes(n);
  plant.tensions(y0, T, e);
  for (int k = 0; k < m; ++k) plant.taut()[k] = e[k] > 0.0 ? 1 : 0;
  CvodeOptions options;
  options.rtol = settings.rtol;
  options.atol = settings.atol;
  options.atol_per_state = Eigen::VectorXd::Constant(2 * n + 2 * m, settings.atol);
  options.atol_per_state.segment(n, n).setConstant(settings.atol_velocity);
  options.atol_per_state.tail(m).setConstant(settings.atol_velocity);
  options.max_steps = settings.max_steps;
  options.context = "simulate_elastic";
  options.interrupt = settings.interrupt;
  CvodeIntegrator integrator(plant, options);
  if (on_gain) on_gain(0.0, y0);
  integrator.restart(0.0, y0);

  const long samples = static_cast<long>(std::floor(duration / settings.output_dt + 1e-9)) + 1;
  const bool extra = duration - static_cast<double>(samples - 1) * settings.output_dt > 1e-12;
  const long N = samples + (extra ? 1 : 0);
  ElasticResult out;
  out.t.resize(N);
  out.X.resize(N, n);
  out.Xd.resize(N, n);
  out.beta.resize(N, m);
  out.beta_dot.resize(N, m);
  out.tensions.resize(N, m);
  out.stretch.resize(N, m);
  out.torques.resize(N, m);
  if (trajectory != nullptr) out.X_desired.resize(N, n);
  if (measured != nullptr) out.x_measured.resize(N, 2 * n);
  out.unstretched_reference = l0ref;
  long recorded = 0;
  auto record = [&](double t, const Eigen::VectorXd& y) {
    plant.evaluate(y);
    plant.tensions(y, T, e);
    torques(t, y, tau);
    const long i = recorded++;
    out.t[i] = t;
    out.X.row(i) = y.head(n).transpose();
    out.Xd.row(i) = y.segment(n, n).transpose();
    out.beta.row(i) = y.segment(2 * n, m).transpose();
    out.beta_dot.row(i) = y.tail(m).transpose();
    out.tensions.row(i) = T.transpose();
    out.stretch.row(i) = e.transpose();
    out.torques.row(i) = tau.transpose();
    if (trajectory != nullptr) {
      trajectory->evaluate(t, Xdes, Xddes, Xdddes);
      out.X_desired.row(i) = Xdes.transpose();
    }
    if (measured != nullptr) out.x_measured.row(i) = measured->transpose();
  };
  record(0.0, y0);
  StopSchedule stops{settings.output_dt, gain_period, duration, std::move(breakpoints)};
  while (recorded < N) {
    const double tout = stops.next();
    while (true) {
      const Eigen::VectorXd& y = integrator.advance(tout, tout);
      if (!integrator.root_found()) break;
      // A cable went slack or re-tensioned: flip its mode, record, restart at the kink.
      const Eigen::VectorXi& dir = integrator.root_directions();
      for (int k = 0; k < m; ++k) {
        if (dir[k] == 0) continue;
        const bool slack = dir[k] < 0;
        if (plant.taut()[k] == (slack ? 0 : 1)) continue;  // already in that mode
        plant.taut()[k] = slack ? 0 : 1;
        out.events.push_back({integrator.time(), k, slack});
      }
      const Eigen::VectorXd y_root = y;
      integrator.restart(integrator.time(), y_root);
      if (integrator.time() >= tout) break;
    }
    const Eigen::VectorXd y = integrator.state();
    const double tol = 1e-12 * std::max(1.0, tout);
    bool restart = false;
    if (std::abs(stops.break_time() - tout) <= tol) {
      ++stops.next_break;
      restart = true;
    }
    if (std::abs(stops.gain_time() - tout) <= tol) {
      ++stops.next_gain;
      on_gain(tout, y);
    }
    if (std::abs(stops.output_time() - tout) <= tol) {
      ++stops.next_output;
      record(tout, y);
    }
    if (restart) integrator.restart(tout, y);
    if (tout >= duration) break;
  }
  out.integrator = integrator.statistics();
  out.root_evaluations = integrator.root_evaluations();
  return out;
}

}  // namespace

ElasticResult simulate_elastic(const Robot& robot, const Eigen::VectorXd& X0,
                               const Eigen::VectorXd& Xd0, const Eigen::VectorXd& T0,
                               const ElasticTorqueLaw& torques, const ElasticSettings& settings) {
  return run_elastic(robot, X0, Xd0, T0, torques, settings, settings.duration, 0.0, GainHook(), {},
                     nullptr, nullptr);
}

ElasticResult simulate_elastic(const Robot& plant, const Trajectory& trajectory,
                               Controller& controller, const ElasticSettings& settings) {
  const int n = plant.num_coordinates();
  require(trajectory.num_coordinates() == n, "the trajectory has " +
                                                 std::to_string(trajectory.num_coordinates()) +
                                                 " coordinates, the plant " + std::to_string(n));
  require(!controller.has_internal_state(),
          "controller " + controller.name() +
              " keeps an internal state (integral action or payload estimation), which the "
              "elastic plant does not drive yet");
  require(std::isfinite(settings.gain_rate) && settings.gain_rate > 0.0,
          "gain_rate must be > 0 Hz");
  const double duration = settings.duration > 0.0 ? settings.duration : trajectory.duration();
  Eigen::VectorXd X0(n), Xd0(n), Xdd0(n);
  trajectory.evaluate(0.0, X0, Xd0, Xdd0);
  const InverseDynamicsResult start = plant.inverse_dynamics(X0, Xd0, Xdd0, settings.payload);
  for (Eigen::Index k = 0; k < start.tensions.size(); ++k) {
    require(start.tensions[k] >= 0.0,
            "the tension of cable " + plant.description().cables[static_cast<std::size_t>(k)].name +
                " at the start of the trajectory is " + format_number(start.tensions[k]) +
                " N: an elastic cable cannot push");
  }
  controller.reset();
  const int m = plant.num_cables();
  auto loop = std::make_shared<Measurement>(controller.robot(), n, m);
  loop->payload = controller.model_payload();
  loop->trajectory = &trajectory;
  loop->breakpoints = trajectory.breakpoints();
  if (settings.measurement == ElasticMeasurement::encoders) {
    require(controller.robot().num_cables() == m && controller.robot().num_coordinates() == n,
            "the controller's model has other numbers of cables or coordinates than the plant");
    // The encoders are calibrated with the plant's unstretched lengths at beta = 0.
    const Eigen::VectorXd ea = per_cable(plant, settings.axial_stiffness,
                                         cable_axial_stiffness(plant), "axial_stiffness", true);
    Eigen::VectorXd model_ea;
    if (settings.stretch_compensation) {
      model_ea =
          settings.model_axial_stiffness.size() == 0
              ? ea
              : per_cable(plant, settings.model_axial_stiffness, ea, "model_axial_stiffness", true);
    }
    loop->estimator = std::make_unique<EncoderEstimator>(
        controller.robot(), unstretched_reference(plant, X0, start.tensions, ea), model_ea);
    require(std::isfinite(settings.measurement_noise_angle) &&
                settings.measurement_noise_angle >= 0.0 &&
                std::isfinite(settings.measurement_noise_rate) &&
                settings.measurement_noise_rate >= 0.0,
            "measurement_noise_angle and measurement_noise_rate must be finite numbers >= 0, got " +
                format_number(settings.measurement_noise_angle) + " rad and " +
                format_number(settings.measurement_noise_rate) + " rad/s");
    loop->noise_angle = settings.measurement_noise_angle;
    loop->noise_rate = settings.measurement_noise_rate;
    loop->normals = NormalSource(settings.noise_seed);
  } else {
    require(settings.measurement_noise_angle == 0.0 && settings.measurement_noise_rate == 0.0,
            "measurement noise is on the encoders: it needs measurement = encoders");
    require(!settings.stretch_compensation,
            "stretch_compensation needs measurement = encoders (the state has no stretch to "
            "compensate)");
  }
  loop->guess = X0;
  const ElasticTorqueLaw law = [&trajectory, &controller, loop](
                                   double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                   Eigen::Ref<Eigen::VectorXd> tau) {
    DesiredMotion& desired = loop->desired;
    if (desired.t != t) {
      trajectory.evaluate(t, desired.X, desired.Xd, desired.Xdd);
      desired.t = t;
    }
    loop->measure(y);
    controller.torques(desired, loop->x, tau);
  };
  const GainHook gain = [&trajectory, &controller, loop](double t, const Eigen::VectorXd& y) {
    loop->draw();  // the encoders' noise of this gain period
    if (!controller.has_state_dependent_gain()) return;
    DesiredMotion& desired = loop->desired;
    if (desired.t != t) {
      trajectory.evaluate(t, desired.X, desired.Xd, desired.Xdd);
      desired.t = t;
    }
    loop->measure(y);
    controller.update_gain(t, loop->x);
  };
  std::vector<double> breaks;
  for (double b : trajectory.breakpoints()) {
    if (b > 0.0 && b < duration) breaks.push_back(b);
  }
  std::sort(breaks.begin(), breaks.end());
  return run_elastic(plant, X0, Xd0, start.tensions, law, settings, duration,
                     1.0 / settings.gain_rate, gain, std::move(breaks), &trajectory, &loop->x);
}

}  // namespace cablerobot
