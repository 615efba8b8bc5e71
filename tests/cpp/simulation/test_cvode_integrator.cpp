// CvodeIntegrator against closed-form solutions, with the failure paths it must report.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "cablerobot/simulation/cvode_integrator.hpp"

namespace cablerobot {
namespace {

using Eigen::VectorXd;

// y'' = -w^2 y as a first-order system.
class Oscillator : public OdeSystem {
 public:
  explicit Oscillator(double w) : w_(w) {}
  int size() const override { return 2; }
  void rhs(double, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> ydot) override {
    ydot(0) = y(1);
    ydot(1) = -w_ * w_ * y(0);
  }
  double w_;
};

// Stiff scalar problem y' = -k (y - cos t), exact solution known (Prothero-Robinson type).
class StiffRelaxation : public OdeSystem {
 public:
  explicit StiffRelaxation(double k) : k_(k) {}
  int size() const override { return 1; }
  void rhs(double t, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> ydot) override {
    ydot(0) = -k_ * (y(0) - std::cos(t)) - std::sin(t);
    max_time_seen = std::max(max_time_seen, t);
  }
  double k_;
  double max_time_seen = -1.0;
};

// f jumps at t_jump; records whether it was ever evaluated past a given time.
class Jump : public OdeSystem {
 public:
  int size() const override { return 1; }
  void rhs(double t, const Eigen::Ref<const VectorXd>&, Eigen::Ref<VectorXd> ydot) override {
    ydot(0) = (t < 0.5) ? 1.0 : -1.0;
    max_time_seen = std::max(max_time_seen, t);
  }
  double max_time_seen = -1.0;
};

class Throwing : public OdeSystem {
 public:
  int size() const override { return 1; }
  void rhs(double t, const Eigen::Ref<const VectorXd>&, Eigen::Ref<VectorXd> ydot) override {
    if (t > 0.25) throw std::domain_error("model left its domain");
    ydot(0) = 1.0;
  }
};

class NotFinite : public OdeSystem {
 public:
  int size() const override { return 1; }
  void rhs(double t, const Eigen::Ref<const VectorXd>&, Eigen::Ref<VectorXd> ydot) override {
    ydot(0) = (t > 0.3) ? std::nan("") : 1.0;
  }
};

// y' = y^2, y(0) = 1: y = 1 / (1 - t), blows up at t = 1.
class BlowUp : public OdeSystem {
 public:
  int size() const override { return 1; }
  void rhs(double, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> ydot) override {
    ydot(0) = y(0) * y(0);
  }
};

TEST(CvodeIntegrator, OscillatorMatchesClosedFormAndConservesEnergy) {
  const double w = 2.0 * M_PI;
  Oscillator system(w);
  CvodeOptions options;
  options.rtol = 1e-10;
  options.atol = 1e-12;
  CvodeIntegrator integrator(system, options);
  VectorXd y0(2);
  y0 << 1.0, 0.0;
  integrator.restart(0.0, y0);
  double worst_state = 0.0;
  double worst_energy = 0.0;
  for (int k = 1; k <= 1000; ++k) {  // ten periods, sampled every 0.01 s
    const double t = 0.01 * k;
    const VectorXd& y = integrator.advance(t, 10.0);
    EXPECT_DOUBLE_EQ(integrator.time(), t);
    worst_state = std::max(worst_state, std::abs(y(0) - std::cos(w * t)));
    const double energy = 0.5 * y(1) * y(1) + 0.5 * w * w * y(0) * y(0);
    worst_energy = std::max(worst_energy, std::abs(energy / (0.5 * w * w) - 1.0));
  }
  EXPECT_LT(worst_state, 1e-7);
  EXPECT_LT(worst_energy, 1e-7);
}

TEST(CvodeIntegrator, StiffProblemIsCheapAndAccurate) {
  StiffRelaxation system(1e5);
  CvodeIntegrator integrator(system, CvodeOptions{});
  VectorXd y0(1);
  y0 << 1.0;
  integrator.restart(0.0, y0);
  const VectorXd& y = integrator.advance(2.0, 2.0);
  EXPECT_NEAR(y(0), std::cos(2.0), 1e-7);
  // An explicit method would need > 1e5 steps for stability; BDF needs a few hundred.
  EXPECT_LT(integrator.statistics().steps, 3000);
  EXPECT_LE(system.max_time_seen, 2.0);
}

TEST(CvodeIntegrator, NeverEvaluatesPastTheStopTime) {
  Jump system;
  CvodeIntegrator integrator(system, CvodeOptions{});
  VectorXd y0(1);
  y0 << 0.0;
  integrator.restart(0.0, y0);
  integrator.advance(0.5, 0.5);
  EXPECT_LE(system.max_time_seen, 0.5);
  EXPECT_NEAR(integrator.state()(0), 0.5, 1e-9);
  integrator.restart(0.5, integrator.state());
  integrator.advance(1.0, 1.0);
  EXPECT_NEAR(integrator.state()(0), 0.0, 1e-9);
  EXPECT_EQ(integrator.statistics().reinitialisations, 1);
}

TEST(CvodeIntegrator, ExceptionFromTheSystemIsRethrown) {
  Throwing system;
  CvodeIntegrator integrator(system, CvodeOptions{});
  integrator.restart(0.0, VectorXd::Zero(1));
  EXPECT_THROW(integrator.advance(1.0, 1.0), std::domain_error);
}

TEST(CvodeIntegrator, NonFiniteRightHandSideIsASimulationErrorWithTheTime) {
  NotFinite system;
  CvodeIntegrator integrator(system, CvodeOptions{});
  integrator.restart(0.0, VectorXd::Zero(1));
  try {
    integrator.advance(1.0, 1.0);
    FAIL() << "expected SimulationError";
  } catch (const SimulationError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("simulate fails: CVODE CVode returned"), std::string::npos) << message;
    EXPECT_NE(message.find("not finite at t = "), std::string::npos) << message;
    // The time reached is the last accepted step, before f became NaN.
    EXPECT_LE(integrator.time(), 0.3);
  }
}

TEST(CvodeIntegrator, BlowUpIsReportedNearTheSingularity) {
  BlowUp system;
  CvodeOptions options;
  options.max_steps = 5000;
  CvodeIntegrator integrator(system, options);
  VectorXd y0(1);
  y0 << 1.0;
  integrator.restart(0.0, y0);
  try {
    integrator.advance(2.0, 2.0);
    FAIL() << "expected SimulationError";
  } catch (const SimulationError& error) {
    EXPECT_NEAR(integrator.time(), 1.0, 1e-3) << error.what();
    EXPECT_NE(std::string(error.what()).find("at t = 0.99"), std::string::npos) << error.what();
  }
}

TEST(CvodeIntegrator, BadArgumentsAreRejected) {
  Oscillator system(1.0);
  CvodeOptions options;
  options.rtol = 0.0;
  EXPECT_THROW(CvodeIntegrator(system, options), std::invalid_argument);
  options = CvodeOptions{};
  options.atol = -1.0;
  EXPECT_THROW(CvodeIntegrator(system, options), std::invalid_argument);
  options = CvodeOptions{};
  options.max_order = 7;
  EXPECT_THROW(CvodeIntegrator(system, options), std::invalid_argument);

  CvodeIntegrator integrator(system, CvodeOptions{});
  EXPECT_THROW(integrator.advance(1.0, 1.0), std::logic_error);
  EXPECT_THROW(integrator.restart(0.0, VectorXd::Zero(3)), std::invalid_argument);
  VectorXd bad(2);
  bad << 1.0, std::nan("");
  EXPECT_THROW(integrator.restart(0.0, bad), std::invalid_argument);
  integrator.restart(0.0, VectorXd::Ones(2));
  EXPECT_THROW(integrator.advance(2.0, 1.0), std::invalid_argument);  // tout > tstop
}

}  // namespace
}  // namespace cablerobot
