// The elastic-cable plant (docs/elastic.md): free vibration conserves energy without damping,
// a cable that must go slack does (tension exactly 0, the instants against the closed form of
// the piecewise-harmonic motion) and re-tensions, and the run converges to the rigid plant's
// as EA grows (first order in 1/EA). Root finding leaves runs without roots unchanged.
#include "cablerobot/simulation/elastic_plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

std::string point_mass_toml(double mass, const std::vector<Eigen::Vector3d>& anchors, double ea,
                            double gravity_z, double rotor_inertia) {
  std::string t = "name = \"pm\"\ngravity = [0.0, 0.0, " + std::to_string(gravity_z) +
                  "]\n[[bodies]]\nname = \"P\"\nmass = " + std::to_string(mass) +
                  "\ninertia = [0.001, 0.001, 0.001]\ndofs = [\"x\", \"y\", \"z\"]\n"
                  "[[points]]\nname = \"p\"\nbody = \"P\"\nposition = [0.0, 0.0, 0.0]\n"
                  "[motor]\ndrum_radius = 0.02\nrotor_inertia = " +
                  std::to_string(rotor_inertia) +
                  "\ndamping = 0.0\nstall_torque = 10.0\nfree_speed = 100.0\n";
  for (std::size_t k = 0; k < anchors.size(); ++k) {
    t += "[[points]]\nname = \"A" + std::to_string(k + 1) + "\"\nbody = \"ground\"\nposition = [" +
         std::to_string(anchors[k].x()) + ", " + std::to_string(anchors[k].y()) + ", " +
         std::to_string(anchors[k].z()) + "]\n";
  }
  for (std::size_t k = 0; k < anchors.size(); ++k) {
    t += "[[cables]]\nname = \"c" + std::to_string(k + 1) + "\"\nroute = [\"A" +
         std::to_string(k + 1) + "\", \"p\"]\n";
    if (ea > 0.0) t += "ea = " + std::to_string(ea) + "\n";
  }
  return t;
}

// tau = r T(y) exactly (T from the stretch, no damping): the drums do not turn (beta'' = 0),
// a locked motor. Computed here from the geometry, not from the plant.
ElasticTorqueLaw locked_motors(const Robot& robot, const Eigen::VectorXd& ea,
                               const Eigen::VectorXd& l0) {
  return [&robot, ea, l0](double, const Eigen::Ref<const Eigen::VectorXd>& y,
                          Eigen::Ref<Eigen::VectorXd> tau) {
    const int n = robot.num_coordinates();
    const Eigen::VectorXd l = robot.cable_lengths(y.head(n));
    for (int k = 0; k < robot.num_cables(); ++k) {
      tau[k] = robot.drum_radii()[k] * std::max(ea[k] * (l[k] - l0[k]) / l0[k], 0.0);
    }
  };
}

TEST(ElasticPlant, FreeVibrationConservesEnergy) {
  const double m = 3.0, g = 9.81, ea = 20000.0;
  const std::vector<Eigen::Vector3d> a = {{1, 1, 1}, {-1, 1, 1}, {-1, -1, 1}, {1, -1, 1}};
  Robot robot(parse_robot_toml(point_mass_toml(m, a, ea, -g, 0.001), "pm4"));
  const Eigen::VectorXd X0 = Eigen::VectorXd::Zero(6);
  Eigen::VectorXd Xd0 = Eigen::VectorXd::Zero(6);
  Xd0.head<3>() << 0.05, -0.03, 0.02;
  const Eigen::VectorXd T0 = Eigen::VectorXd::Constant(4, m * g * std::sqrt(3.0) / 4.0);
  const Eigen::VectorXd EA = Eigen::VectorXd::Constant(4, ea);
  const Eigen::VectorXd l = robot.cable_lengths(X0);
  const Eigen::VectorXd l0 = l.cwiseProduct(EA).cwiseQuotient(EA + T0);
  const ElasticTorqueLaw law = locked_motors(robot, EA, l0);
  // E = 1/2 m v^2 + m g z + sum EA e^2 / (2 l0): the drums do not move, so tau does no work.
  // The drift must shrink with the tolerance (integration error, not a model that creates or
  // destroys energy).
  const double kinetic0 = 0.5 * m * Xd0.squaredNorm();
  auto drift = [&](double rtol) {
    ElasticSettings s;
    s.duration = 1.0;
    s.output_dt = 0.01;
    s.rtol = rtol;
    s.atol = 1e-2 * rtol;
    s.atol_velocity = rtol;
    const ElasticResult r = simulate_elastic(robot, X0, Xd0, T0, law, s);
    EXPECT_LT((r.unstretched_reference - l0).norm(), 1e-15);
    EXPECT_TRUE(r.events.empty());
    EXPECT_LT(r.beta.cwiseAbs().maxCoeff(), 1e-9);  // the drums held still
    auto energy = [&](Eigen::Index i) {
      const Eigen::Vector3d v = r.Xd.row(i).head<3>().transpose();
      const Eigen::VectorXd li = robot.cable_lengths(r.X.row(i).transpose());
      double e = 0.5 * m * v.squaredNorm() + m * g * r.X(i, 2);
      for (int k = 0; k < 4; ++k) e += ea * std::pow(li[k] - l0[k], 2) / (2.0 * l0[k]);
      return e;
    };
    double worst = 0.0, moved = 0.0;
    for (Eigen::Index i = 0; i < r.t.size(); ++i) {
      worst = std::max(worst, std::abs(energy(i) - energy(0)));
      moved = std::max(moved, (r.X.row(i).head<3>()).norm());
    }
    EXPECT_GT(moved, 5e-4);  // it vibrates
    return worst / kinetic0;
  };
  const double loose = drift(1e-7), tight = drift(1e-10);
  EXPECT_LT(tight, 1e-5) << "relative energy drift " << tight;
  EXPECT_LT(tight, 0.1 * loose) << loose << " -> " << tight;
}

TEST(ElasticPlant, CableGoesSlackAndRetensions) {
  // Two opposed cables along x, no gravity; cable 2 goes slack when x exceeds its stretch e0.
  const double m = 2.0, L = 0.8, ea = 10000.0, T0v = 20.0, v = 0.3;
  Robot robot(parse_robot_toml(point_mass_toml(m, {{-L, 0, 0}, {L, 0, 0}}, ea, 0.0, 0.001), "pm2"));
  const Eigen::VectorXd X0 = Eigen::VectorXd::Zero(6);
  Eigen::VectorXd Xd0 = Eigen::VectorXd::Zero(6);
  Xd0[0] = v;
  const Eigen::Vector2d T0(T0v, T0v), EA(ea, ea);
  const double l0 = L * ea / (ea + T0v), e0 = L - l0, k = ea / l0;
  ElasticSettings s;
  s.duration = 0.12;
  s.output_dt = 1e-4;
  const ElasticTorqueLaw law = locked_motors(robot, EA, Eigen::Vector2d(l0, l0));
  const ElasticResult r = simulate_elastic(robot, X0, Xd0, T0, law, s);
  // Closed form: both taut, x = (v/w) sin(w t), w = sqrt(2k/m), until x = e0; then one spring,
  // xi = x + e0 = 2 e0 cos(w1 t') + (v1/w1) sin(w1 t'), w1 = sqrt(k/m), back at 2 e0 after
  // t' = 2 atan2(v1/w1, 2 e0) / w1.
  const double w = std::sqrt(2.0 * k / m), w1 = std::sqrt(k / m);
  ASSERT_LT(e0 * w / v, 1.0);
  const double t_slack = std::asin(e0 * w / v) / w;
  const double v1 = v * std::cos(w * t_slack);
  const double t_taut = t_slack + 2.0 * std::atan2(v1 / w1, 2.0 * e0) / w1;
  ASSERT_GE(r.events.size(), 2u);
  EXPECT_EQ(r.events[0].cable, 1);
  EXPECT_TRUE(r.events[0].slack);
  EXPECT_NEAR(r.events[0].time, t_slack, 1e-7);
  EXPECT_EQ(r.events[1].cable, 1);
  EXPECT_FALSE(r.events[1].slack);
  EXPECT_NEAR(r.events[1].time, t_taut, 1e-6);
  long slack_samples = 0;
  for (Eigen::Index i = 0; i < r.t.size(); ++i) {
    const bool inside = r.t[i] > r.events[0].time && r.t[i] < r.events[1].time;
    if (inside) {
      EXPECT_EQ(r.tensions(i, 1), 0.0) << "t = " << r.t[i];  // exactly zero
      EXPECT_LT(r.stretch(i, 1), 0.0);
      ++slack_samples;
    } else if (r.t[i] < r.events[0].time) {
      EXPECT_GT(r.tensions(i, 1), 0.0);
    }
    if (r.t[i] < r.events[1].time) EXPECT_GT(r.tensions(i, 0), 0.0);
  }
  EXPECT_GT(slack_samples, 10);
  EXPECT_GT(r.root_evaluations, 0);
}

// The rigid plant with motors (Mt X'' + Nt X' + h + D = -L^T diag(1/r) tau), integrated here.
class RigidPlant : public OdeSystem {
 public:
  RigidPlant(const Robot& robot, ElasticTorqueLaw law) : robot_(robot), law_(std::move(law)) {}
  int size() const override { return 2 * robot_.num_coordinates(); }
  void rhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
           Eigen::Ref<Eigen::VectorXd> ydot) override {
    const int n = robot_.num_coordinates(), m = robot_.num_cables();
    Eigen::VectorXd tau(m), yy = Eigen::VectorXd::Zero(2 * n + 2 * m);
    yy.head(2 * n) = y;
    law_(t, yy, tau);
    ydot.head(n) = y.tail(n);
    ydot.tail(n) = robot_.forward_dynamics(y.head(n), y.tail(n), tau);
  }

 private:
  const Robot& robot_;
  ElasticTorqueLaw law_;
};

TEST(ElasticPlant, ConvergesToRigidAsEaGrows) {
  const double m = 3.0, g = 9.81;
  const std::vector<Eigen::Vector3d> a = {{1, 1, 1}, {-1.2, 0.9, 1.1}, {-1, -1, 0.9}, {0.8, -1, 1}};
  Robot rigid(parse_robot_toml(point_mass_toml(m, a, 0.0, -g, 0.001), "rigid"));
  Eigen::VectorXd X0 = Eigen::VectorXd::Zero(6);
  X0.head<3>() << 0.05, -0.02, 0.0;
  const Eigen::VectorXd T0 = rigid.static_tensions(X0);
  ASSERT_GT(T0.minCoeff(), 1.0);
  const Eigen::VectorXd r = rigid.drum_radii();
  const ElasticTorqueLaw law = [T0, r](double t, const Eigen::Ref<const Eigen::VectorXd>&,
                                       Eigen::Ref<Eigen::VectorXd> tau) {
    for (int k = 0; k < 4; ++k)
      tau[k] = r[k] * T0[k] * (1.0 + 0.3 * std::sin(2 * M_PI * 3 * t + k));
  };
  const double duration = 0.4;
  RigidPlant plant(rigid, law);
  CvodeOptions options;
  options.rtol = 1e-10;
  options.atol = 1e-12;
  CvodeIntegrator integrator(plant, options);
  Eigen::VectorXd y0 = Eigen::VectorXd::Zero(12);
  y0.head(6) = X0;
  integrator.restart(0.0, y0);
  const Eigen::VectorXd rigid_end = integrator.advance(duration, duration).head(3);
  ASSERT_GT((rigid_end - X0.head(3)).norm(), 1e-3);  // it moves
  std::vector<double> errors;
  for (const double ea : {1e4, 1e5, 1e6}) {
    ElasticSettings s;
    s.duration = duration;
    s.output_dt = duration;
    s.axial_stiffness = Eigen::VectorXd::Constant(4, ea);
    s.rtol = 1e-10;
    s.atol = 1e-12;
    s.atol_velocity = 1e-10;
    const ElasticResult e = simulate_elastic(rigid, X0, Eigen::VectorXd::Zero(6), T0, law, s);
    errors.push_back((e.X.row(e.t.size() - 1).head<3>().transpose() - rigid_end).norm());
  }
  for (std::size_t i = 0; i + 1 < errors.size(); ++i) {
    EXPECT_GT(errors[i] / errors[i + 1], 5.0)
        << "EA x10: error " << errors[i] << " -> " << errors[i + 1];
  }
  EXPECT_LT(errors.back(), 1e-4);
}

// Closed loop on the paper path (dual_stage), cables with a 1 ms relaxation time (CA = 1e-3 s
// EA): computed torque and LQR on the elastic plant approach the rigid simulator's run as EA
// grows. (Without cable damping both diverge within 0.3 s at EA = 1e5 and 1e6 N:
// docs/elastic.md.)
TEST(ElasticPlant, ClosedLoopApproachesRigidRun) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates();
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  for (const ControllerType type : {ControllerType::kComputedTorque, ControllerType::kLqr}) {
    ControllerSettings c;
    c.type = type;
    SimulationSettings rs;
    rs.duration = 0.3;
    rs.output_dt = 0.01;
    const SimulationResult rigid = simulate(robot, *path, c, rs);
    std::vector<double> gaps;
    for (const double ea : {1e5, 1e6}) {
      ElasticSettings s;
      s.duration = rs.duration;
      s.output_dt = rs.output_dt;
      s.axial_stiffness = Eigen::VectorXd::Constant(robot.num_cables(), ea);
      s.axial_damping = 1e-3 * s.axial_stiffness;
      auto controller = make_controller(robot, c);
      const ElasticResult e = simulate_elastic(robot, *path, *controller, s);
      ASSERT_EQ(e.t.size(), rigid.t.size());
      EXPECT_LT((e.t - rigid.t).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT((e.X_desired - rigid.X_desired).cwiseAbs().maxCoeff(), 1e-12);
      gaps.push_back((e.X - rigid.X).leftCols(n).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(gaps[1], gaps[0]) << static_cast<int>(type);
    EXPECT_LT(gaps[1], 1e-6) << static_cast<int>(type);
  }
}

TEST(ElasticPlant, RefusesRigidCablesAndBadSettings) {
  Robot rigid(
      parse_robot_toml(point_mass_toml(2.0, {{-1, 0, 0}, {1, 0, 0}}, 0.0, 0.0, 0.001), "r"));
  const ElasticTorqueLaw none = [](double, const Eigen::Ref<const Eigen::VectorXd>&,
                                   Eigen::Ref<Eigen::VectorXd> tau) { tau.setZero(); };
  const Eigen::VectorXd X0 = Eigen::VectorXd::Zero(6);
  try {
    simulate_elastic(rigid, X0, X0, Eigen::Vector2d(1, 1), none, ElasticSettings{});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cable c1"), std::string::npos) << e.what();
  }
  ElasticSettings s;
  s.axial_stiffness = Eigen::Vector2d(1e4, 1e4);
  s.duration = -1.0;
  EXPECT_THROW(simulate_elastic(rigid, X0, X0, Eigen::Vector2d(1, 1), none, s),
               std::invalid_argument);
  s.duration = 0.1;
  EXPECT_THROW(simulate_elastic(rigid, X0, X0, Eigen::Vector2d(-1, 1), none, s),
               std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
