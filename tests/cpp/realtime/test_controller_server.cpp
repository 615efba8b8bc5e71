// The controller process's cycle (ControllerServer) against a scripted plant on loopback:
// torques equal to an independent controller fed the same states, the sequence counters,
// the deadline policy's bookkeeping, the safe stop of a lost plant, and no cycle allocates.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/realtime/controller_server.hpp"
#include "cablerobot/realtime/protocol.hpp"
#include "cablerobot/realtime/state_validator.hpp"

// After every other header (it defines malloc & co., declared by the system headers).
#include "allocation_counter.hpp"

namespace cablerobot::realtime {
namespace {

using Eigen::VectorXd;

struct Fixture {
  Robot robot = load_robot("dual_stage");
  TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  int n = robot.num_coordinates(), m = robot.num_cables();
  UdpSocket server_socket{Endpoint{"127.0.0.1", 0}};
  UdpSocket plant{Endpoint{"127.0.0.1", 0}};
  sockaddr_in to = UdpSocket::address(Endpoint{"127.0.0.1", server_socket.local_port()});
  MessageBuffer out{}, in{};

  // The desired state at t.
  VectorXd desired_state(double t) const {
    VectorXd X(n), V(n), A(n), x(2 * n);
    path->evaluate(t, X, V, A);
    x << X, V;
    return x;
  }
  // A state near the desired one at t (a few mm and mrad off, so the feedback matters).
  VectorXd state(double t) const {
    VectorXd x = desired_state(t);
    for (int i = 0; i < 2 * n; ++i) x(i) += 1e-3 * std::sin(3.0 * i + 10.0 * t);
    return x;
  }
  // A controller of settings `c` independent of the server's, with the server's initial gain
  // (solved at the desired start).
  std::unique_ptr<Controller> reference_controller(const ControllerSettings& c) const {
    std::unique_ptr<Controller> ref = make_controller(robot, c);
    ref->update_gain(0.0, desired_state(0.0));
    return ref;
  }
  void send(std::uint32_t sequence, double t, const VectorXd& x, std::uint16_t flags = 0) {
    const std::size_t length = encode_message(kStateMagic, sequence, t, flags, x, out);
    ASSERT_TRUE(plant.send_to(out.data(), length, to));
  }
  // The reply to the last state (waits up to 5 s: the test must not hang).
  bool reply(MessageHeader& header, VectorXd& tau) {
    tau.resize(m);
    const long got = plant.receive(in.data(), in.size(), 5.0, nullptr);
    return got > 0 && decode_message(in.data(), static_cast<std::size_t>(got), kTorqueMagic, m,
                                     header, tau) == DecodeStatus::kOk;
  }
};

// Torques of an independent controller that saw the same calls.
VectorXd reference_torques(Controller& c, const Trajectory& path, double t, const VectorXd& x) {
  DesiredMotion d(path.num_coordinates());
  path.evaluate(t, d.X, d.Xd, d.Xdd);
  d.t = t;
  VectorXd tau(c.num_inputs());
  c.torques(d, x, tau);
  return tau;
}

TEST(ControllerServer, PolicyOffAnswersLikeTheControllerAndCountsSequences) {
  Fixture f;
  ControllerSettings c;  // SDRE, paper weights
  ServerSettings s;
  s.deadline_policy = false;
  s.plant_timeout = 2.0;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{false};
  StopReason reason{};
  std::thread thread([&] { reason = server.run(stop); });

  // The reference: a fresh SDRE with the server's initial gain (at the desired start).
  std::unique_ptr<Controller> ref = f.reference_controller(c);

  MessageHeader header;
  VectorXd tau;
  const std::uint32_t order[] = {1, 2, 3, 5, 4, 5, 6};  // 4 lost; then 4 and 5 come late
  for (std::uint32_t seq : order) {
    const double t = 0.001 * seq;
    const VectorXd x = f.state(t);
    const bool fresh = seq != 4 && !(seq == 5 && header.sequence == 5);
    f.send(seq, t, x, seq == 6 ? kStateFinal : 0);
    if (!fresh) continue;  // dropped, no answer
    ASSERT_TRUE(f.reply(header, tau)) << "no reply to state " << seq;
    EXPECT_EQ(header.sequence, seq);
    EXPECT_EQ(header.flags, 0);
    ref->update_gain(t, x);
    const VectorXd expected = reference_torques(*ref, *f.path, t, x);
    EXPECT_LE((tau - expected).norm(), 1e-12 * expected.norm()) << "state " << seq;
  }
  // A malformed datagram is counted, not answered (sent before the final state is served
  // would race; the counters below are read after the run ends).
  thread.join();
  EXPECT_EQ(reason, StopReason::kPlantFinished);
  const ServerStatistics& st = server.statistics();
  EXPECT_EQ(st.cycles, 5);
  EXPECT_EQ(st.lost_states, 1);
  EXPECT_EQ(st.out_of_order, 2);
  EXPECT_EQ(st.gain_updates, 5);
  EXPECT_EQ(st.late_gain_cycles, 0);
  EXPECT_EQ(server.cycle_times().count(), 5);
}

TEST(ControllerServer, IntegralActionAndEstimatorAdvanceOncePerCycle) {
  Fixture f;
  ControllerSettings c;  // SDRE with integral action and the payload estimator
  c.integral.enabled = true;
  c.estimator.enabled = true;
  ServerSettings s;
  s.deadline_policy = false;
  s.plant_timeout = 2.0;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{false};
  std::thread thread([&] { server.run(stop); });

  // The reference sees the server's calls: the gain, then advance (dt since the last state).
  std::unique_ptr<Controller> ref = f.reference_controller(c);
  MessageHeader header;
  VectorXd tau;
  DesiredMotion d(f.n);
  for (std::uint32_t seq = 1; seq <= 5; ++seq) {
    const double t = 0.001 * seq;
    const VectorXd x = f.state(t);
    f.send(seq, t, x, seq == 5 ? kStateFinal : 0);
    ASSERT_TRUE(f.reply(header, tau)) << "no reply to state " << seq;
    ref->update_gain(t, x);
    f.path->evaluate(t, d.X, d.Xd, d.Xdd);
    d.t = t;
    ref->advance(t, d, x, seq == 1 ? 0.0 : 0.001);
    // The estimate's first updates ask for more than some motors give: the reply carries the
    // command limited to the envelope at the state's motor speeds (the torque guard), flagged.
    VectorXd expected = reference_torques(*ref, *f.path, t, x);
    const VectorXd limits = f.robot.torque_limits(f.robot.motor_speeds(x.head(f.n), x.tail(f.n)));
    bool limited = false;
    for (int k = 0; k < f.m; ++k) {
      const double bound = std::max(0.0, limits(k));
      if (std::abs(expected(k)) > bound) limited = true;
      expected(k) = std::max(-bound, std::min(bound, expected(k)));
    }
    EXPECT_LE((tau - expected).norm(), 1e-12 * expected.norm()) << "state " << seq;
    EXPECT_EQ((header.flags & kTorqueLimited) != 0, limited) << "state " << seq;
  }
  thread.join();
  EXPECT_EQ(ref->diagnostics().state_advances, 5);
  // The integral moved: the torques differ from a controller without the integral's history.
  auto& riccati = dynamic_cast<RiccatiFeedbackController&>(*ref);
  EXPECT_GT(riccati.integral_state().norm(), 0.0);
}

TEST(ControllerServer, PolicyOnUsesTheGainOfThePreviousStateAndCountsEveryCycle) {
  Fixture f;
  ControllerSettings c;
  ServerSettings s;
  s.plant_timeout = 2.0;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{false};
  std::thread thread([&] { server.run(stop); });

  std::unique_ptr<Controller> ref = f.reference_controller(c);

  MessageHeader header;
  VectorXd tau;
  // State 1: the initial gain. State 2, sent after the worker had ample time: the gain solved
  // at state 1 (the worker's controller saw the same warm-start sequence as `ref`).
  const VectorXd x1 = f.state(0.001), x2 = f.state(0.002);
  f.send(1, 0.001, x1);
  ASSERT_TRUE(f.reply(header, tau));
  EXPECT_EQ(header.flags, 0);
  VectorXd expected = reference_torques(*ref, *f.path, 0.001, x1);
  EXPECT_LE((tau - expected).norm(), 1e-12 * expected.norm());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  f.send(2, 0.002, x2);
  ASSERT_TRUE(f.reply(header, tau));
  EXPECT_EQ(header.flags, 0);
  ref->update_gain(0.001, x1);
  expected = reference_torques(*ref, *f.path, 0.002, x2);
  EXPECT_LE((tau - expected).norm(), 1e-12 * expected.norm());

  // A burst without waiting: some updates may be late (depends on the machine). Every cycle
  // after the first either takes a new gain, reports a failed one or keeps the previous one,
  // and exactly the kept ones are flagged in their replies.
  long flagged = 0;
  for (std::uint32_t seq = 3; seq <= 60; ++seq) {
    const double t = 0.001 * seq;
    f.send(seq, t, f.state(t), seq == 60 ? kStateFinal : 0);
    ASSERT_TRUE(f.reply(header, tau));
    EXPECT_EQ(header.sequence, seq);
    if (header.flags & kTorqueGainHeld) ++flagged;
  }
  thread.join();
  const ServerStatistics& st = server.statistics();
  EXPECT_EQ(st.cycles, 60);
  EXPECT_EQ(st.gain_updates + st.late_gain_cycles + st.gain_failures, st.cycles - 1);
  EXPECT_EQ(flagged, st.late_gain_cycles + st.gain_failures);
  EXPECT_EQ(st.gain_failures, 0);
  EXPECT_EQ(st.lost_states + st.out_of_order + st.malformed, 0);
}

TEST(ControllerServer, LostPlantGetsTheHoldingTorquesAndTheServerStops) {
  Fixture f;
  ControllerSettings c;
  c.type = ControllerType::kComputedTorque;
  ServerSettings s;
  s.plant_timeout = 0.05;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{false};
  StopReason reason{};
  std::thread thread([&] { reason = server.run(stop); });
  MessageHeader header;
  VectorXd tau;
  const VectorXd x = f.state(0.01);
  f.send(1, 0.01, x);
  ASSERT_TRUE(f.reply(header, tau));
  // Then silence: the server must give up by itself and send its safe torques.
  ASSERT_TRUE(f.reply(header, tau)) << "no safe-stop message";
  thread.join();
  EXPECT_EQ(reason, StopReason::kPlantLost);
  EXPECT_EQ(header.flags, kTorqueSafeStop);
  EXPECT_EQ(header.sequence, 1u);
  // Independently: the static torques at the last pose hold it (zero acceleration).
  const VectorXd zero = VectorXd::Zero(f.n);
  EXPECT_LE(f.robot.forward_dynamics(x.head(f.n), zero, tau, 0.0).norm(), 1e-8);
}

TEST(ControllerServer, NoPlantAndInterruptStopWithoutHanging) {
  Fixture f;
  ControllerSettings c;
  c.type = ControllerType::kLqr;
  ServerSettings s;
  s.first_state_timeout = 0.05;
  {
    ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
    std::atomic<bool> stop{false};
    EXPECT_EQ(server.run(stop), StopReason::kNoPlant);
  }
  s.first_state_timeout = 100.0;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{true};
  EXPECT_EQ(server.run(stop), StopReason::kInterrupted);
}

TEST(ControllerServer, CyclesAllocateNothing) {
  // The counter sees every thread: the server's cycle, its gain worker and this test's plant
  // (which only sends and receives precomputed messages inside the window).
  for (bool policy : {false, true}) {
    Fixture f;
    ControllerSettings c;
    ServerSettings s;
    s.deadline_policy = policy;
    s.plant_timeout = 2.0;
    ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
    std::atomic<bool> stop{false};
    std::thread thread([&] { server.run(stop); });
    std::vector<VectorXd> states;
    for (int seq = 0; seq <= 40; ++seq) states.push_back(f.state(0.001 * seq));
    MessageHeader header;
    VectorXd tau(f.m);
    for (std::uint32_t seq = 1; seq <= 5; ++seq) {  // warm-up cycles
      f.send(seq, 0.001 * seq, states[seq]);
      ASSERT_TRUE(f.reply(header, tau));
    }
    long allocations = 0;
    {
      CountAllocations counter;
      for (std::uint32_t seq = 6; seq <= 39; ++seq) {
        f.send(seq, 0.001 * seq, states[seq]);
        if (!f.reply(header, tau)) break;
      }
      allocations = counter.count();
    }
    f.send(40, 0.04, states[40], kStateFinal);
    ASSERT_TRUE(f.reply(header, tau));
    thread.join();
    EXPECT_EQ(server.statistics().cycles, 40) << "deadline policy " << policy;
    EXPECT_EQ(allocations, 0) << "deadline policy " << policy;
  }
}

// The holding torques at pose X: zero acceleration at rest (independent of the server's
// inverse dynamics: the forward dynamics of the same model).
void expect_holds(const Fixture& f, const VectorXd& x, const VectorXd& tau) {
  const VectorXd zero = VectorXd::Zero(f.n);
  EXPECT_LE(f.robot.forward_dynamics(x.head(f.n), zero, tau, 0.0).norm(), 1e-8);
}

// Every torque within the envelope at the motor speeds of state x (computed here).
void expect_within_envelope(const Fixture& f, const VectorXd& x, const VectorXd& tau) {
  const VectorXd limits = f.robot.torque_limits(f.robot.motor_speeds(x.head(f.n), x.tail(f.n)));
  for (int k = 0; k < f.m; ++k) EXPECT_LE(std::abs(tau(k)), std::max(0.0, limits(k))) << k;
}

TEST(ControllerServer, RefusesTheReportedHostileStatesWithTheSafeTorquesAndGoesOn) {
  // Issue 22: H1 (time 1e300 after t = 0 killed the process, no safe stop), H2 (positions
  // 1e300, velocities 1e6, time 1e20 got torques of 3e300, 4.7e6, 1.1e35 N m) and a backward
  // step (item 3: used with dt = 0). Each is answered with the holding torques of the last
  // accepted pose, flagged and counted by reason; the good states around them are served as
  // before (the same torques as an independent controller fed only the good states).
  for (bool policy : {false, true}) {
    Fixture f;
    ControllerSettings c;
    c.integral.enabled = true;  // the integral must not see the refused states
    ServerSettings s;
    s.deadline_policy = policy;
    s.plant_timeout = 2.0;
    ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
    std::atomic<bool> stop{false};
    StopReason reason{};
    std::thread thread([&] { reason = server.run(stop); });
    std::unique_ptr<Controller> ref = f.reference_controller(c);
    DesiredMotion d(f.n);
    MessageHeader header;
    VectorXd tau;
    VectorXd accepted = f.state(0.0);
    double last_t = 0.0;
    bool first = true;
    const auto good = [&](std::uint32_t seq, double t, std::uint16_t flags = 0) {
      const VectorXd x = f.state(t);
      f.send(seq, t, x, flags);
      ASSERT_TRUE(f.reply(header, tau)) << "no reply to state " << seq;
      EXPECT_EQ(header.sequence, seq);
      EXPECT_EQ(header.flags & (kTorqueRefused | kTorqueSafeStop), 0);
      if (!policy) {
        ref->update_gain(t, x);
        f.path->evaluate(t, d.X, d.Xd, d.Xdd);
        d.t = t;
        ref->advance(t, d, x, first ? 0.0 : t - last_t);
        const VectorXd expected = reference_torques(*ref, *f.path, t, x);
        EXPECT_LE((tau - expected).norm(), 1e-12 * expected.norm()) << "state " << seq;
      }
      first = false;
      last_t = t;
      accepted = x;
    };
    const auto bad = [&](std::uint32_t seq, double t, const VectorXd& x) {
      f.send(seq, t, x);
      ASSERT_TRUE(f.reply(header, tau)) << "no reply to state " << seq;
      EXPECT_EQ(header.sequence, seq);
      EXPECT_EQ(header.flags & kTorqueRefused, kTorqueRefused);
      EXPECT_EQ(header.flags & kTorqueSafeStop, 0);
      expect_holds(f, accepted, tau);
      expect_within_envelope(f, accepted, tau);
    };
    good(1, 0.0);
    bad(2, 1e300, f.state(0.0));  // H1
    VectorXd x = f.state(0.001);
    x.head(f.n).setConstant(1e300);
    bad(3, 0.001, x);  // H2: positions
    x = f.state(0.001);
    x.tail(f.n).setConstant(1e6);
    bad(4, 0.001, x);              // H2: velocities
    bad(5, 1e20, f.state(0.001));  // H2: time
    good(6, 0.002);
    bad(7, 0.001, f.state(0.001));  // backward
    good(8, 0.003, kStateFinal);
    thread.join();
    EXPECT_EQ(reason, StopReason::kPlantFinished);
    const ServerStatistics& st = server.statistics();
    EXPECT_EQ(st.cycles, 3);
    EXPECT_EQ(st.refused, 5);
    EXPECT_EQ(st.refused_by[static_cast<int>(Refusal::kTimeJump)], 2);
    EXPECT_EQ(st.refused_by[static_cast<int>(Refusal::kPose)], 1);
    EXPECT_EQ(st.refused_by[static_cast<int>(Refusal::kSpeed)], 1);
    EXPECT_EQ(st.refused_by[static_cast<int>(Refusal::kTimeBackward)], 1);
    EXPECT_EQ(st.last_refusal.sequence, 7u);
    EXPECT_EQ(st.lost_states + st.out_of_order + st.malformed, 0);
    EXPECT_NE(server.describe_last_refusal().find(
                  "state #7 at t = 0.001 s: its time 0.001 s is earlier than the last accepted "
                  "state's (t = 0.002 s)"),
              std::string::npos)
        << server.describe_last_refusal();
  }
}

TEST(ControllerServer, RepeatedRefusalsStopWithTheSafeStop) {
  Fixture f;
  ControllerSettings c;
  c.type = ControllerType::kComputedTorque;
  ServerSettings s;
  s.plant_timeout = 2.0;
  s.max_refusals = 3;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{false};
  StopReason reason{};
  std::thread thread([&] { reason = server.run(stop); });
  MessageHeader header;
  VectorXd tau;
  const VectorXd x = f.state(0.5);
  f.send(1, 0.5, x);
  ASSERT_TRUE(f.reply(header, tau));
  // Two refused, one good (the count starts again), then three refused: the third stops.
  const std::uint32_t sequence[] = {2, 3, 4, 5, 6, 7};
  const double times[] = {1e300, 0.4, 0.501, 1e300, 1e300, 1e300};
  for (int i = 0; i < 6; ++i) {
    f.send(sequence[i], times[i], i == 2 ? f.state(0.501) : x);
    ASSERT_TRUE(f.reply(header, tau)) << i;
    EXPECT_EQ(header.sequence, sequence[i]);
    const std::uint16_t expected =
        i == 2 ? 0 : (i == 5 ? kTorqueRefused | kTorqueSafeStop : kTorqueRefused);
    EXPECT_EQ(header.flags & (kTorqueRefused | kTorqueSafeStop), expected) << i;
  }
  thread.join();
  EXPECT_EQ(reason, StopReason::kStatesRefused);
  expect_holds(f, f.state(0.501), tau);
  const ServerStatistics& st = server.statistics();
  EXPECT_EQ(st.refused, 5);
  EXPECT_EQ(st.refused_in_a_row, 3);
  EXPECT_EQ(st.cycles, 2);
}

TEST(ControllerServer, FirstStateRefusedGetsTheHoldOfTheDesiredStart) {
  Fixture f;
  ControllerSettings c;
  c.type = ControllerType::kLqr;
  ServerSettings s;
  s.plant_timeout = 2.0;
  s.max_refusals = 1;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{false};
  StopReason reason{};
  std::thread thread([&] { reason = server.run(stop); });
  MessageHeader header;
  VectorXd tau;
  f.send(1, 1e20, f.state(0.0));
  ASSERT_TRUE(f.reply(header, tau));
  thread.join();
  EXPECT_EQ(reason, StopReason::kStatesRefused);
  EXPECT_EQ(header.flags, kTorqueRefused | kTorqueSafeStop);
  expect_holds(f, f.desired_state(0.0), tau);
  EXPECT_EQ(server.statistics().refused_by[static_cast<int>(Refusal::kTimeRange)], 1);
}

TEST(ControllerServer, TorquesBeyondTheEnvelopeAreReplacedByTheBoundFlaggedAndCounted) {
  // An accepted state 4 cm below the desired pose: the computed-torque law asks for more
  // than the motors give. The reply carries the command (an independent controller's)
  // limited to the envelope at the state's motor speeds, and the flag.
  Fixture f;
  ControllerSettings c;
  c.type = ControllerType::kComputedTorque;
  ServerSettings s;
  s.plant_timeout = 2.0;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{false};
  std::thread thread([&] { server.run(stop); });
  std::unique_ptr<Controller> ref = f.reference_controller(c);
  MessageHeader header;
  VectorXd tau;
  VectorXd x = f.state(1.0);
  x(8) -= 0.04;  // C's z
  f.send(1, 1.0, x, kStateFinal);
  ASSERT_TRUE(f.reply(header, tau));
  thread.join();
  const VectorXd command = reference_torques(*ref, *f.path, 1.0, x);
  const VectorXd limits = f.robot.torque_limits(f.robot.motor_speeds(x.head(f.n), x.tail(f.n)));
  int beyond = 0;
  for (int k = 0; k < f.m; ++k) {
    const double bound = std::max(0.0, limits(k));
    if (std::abs(command(k)) > bound) ++beyond;
    EXPECT_NEAR(tau(k), std::max(-bound, std::min(bound, command(k))), 1e-12) << k;
  }
  ASSERT_GT(beyond, 0) << "the test state must ask for more than the envelope";
  EXPECT_EQ(header.flags & kTorqueLimited, kTorqueLimited);
  const ServerStatistics& st = server.statistics();
  EXPECT_EQ(st.limited_replies, 1);
  EXPECT_EQ(st.limited_torques, beyond);
  EXPECT_GT(st.largest_excess, 0.0);
  EXPECT_EQ(st.refused, 0);
}

TEST(ControllerServer, RefusedStatesAllocateNothing) {
  Fixture f;
  ControllerSettings c;
  ServerSettings s;
  s.plant_timeout = 2.0;
  s.max_refusals = 1000;
  ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
  std::atomic<bool> stop{false};
  std::thread thread([&] { server.run(stop); });
  VectorXd far = f.state(0.0);
  far.head(f.n).setConstant(1e300);
  MessageHeader header;
  VectorXd tau(f.m);
  std::uint32_t seq = 1;
  for (; seq <= 4; ++seq) {  // warm-up: good and refused states
    f.send(seq, 0.001 * seq, seq % 2 == 0 ? far : f.state(0.001 * seq));
    ASSERT_TRUE(f.reply(header, tau));
  }
  std::vector<VectorXd> states;
  for (int k = 0; k < 40; ++k) states.push_back(f.state(0.001 * (seq + k)));
  long allocations = 0;
  {
    CountAllocations counter;
    for (int k = 0; k < 30; ++k, ++seq) {
      f.send(seq, 0.001 * seq, k % 3 == 0 ? far : states[static_cast<std::size_t>(k)]);
      if (!f.reply(header, tau)) break;
    }
    allocations = counter.count();
  }
  f.send(seq, 0.001 * seq, f.state(0.001 * seq), kStateFinal);
  ASSERT_TRUE(f.reply(header, tau));
  thread.join();
  EXPECT_EQ(server.statistics().refused, 2 + 10);
  EXPECT_EQ(allocations, 0);
}

// The skip rule in the controller process (issue 30 item 4): with a gain tolerance, the gain a
// cycle applies is the one an independent controller with the same policy finds from the same
// states (kept CARE solutions included), kept updates are counted, and the deadline policy
// still decides what a cycle uses: the gain ready from the previous state, else (late) the
// previous gain, flagged. With the policy off the update runs in the cycle, as before.
TEST(ControllerServer, GainToleranceKeepsSolutionsAndTheDeadlinePolicyStillDecides) {
  for (bool policy : {true, false}) {
    Fixture f;
    ControllerSettings c;
    ServerSettings s;
    s.plant_timeout = 2.0;
    s.deadline_policy = policy;
    s.gain_tolerance = 1e-2;  // 1 ms apart the gain moves by about 5e-5: most updates keep P
    ControllerServer server(f.robot, *f.path, c, s, f.server_socket);
    std::atomic<bool> stop{false};
    std::thread thread([&] { server.run(stop); });

    std::unique_ptr<Controller> ref = make_controller(f.robot, c);
    GainUpdatePolicy gp;
    gp.reuse_tolerance = s.gain_tolerance;
    ref->set_gain_update_policy(gp);
    ref->update_gain(0.0, f.desired_state(0.0));

    MessageHeader header;
    VectorXd tau;
    double previous_t = 0.0;
    VectorXd previous_x;
    for (std::uint32_t seq = 1; seq <= 8; ++seq) {
      const double t = 0.001 * seq;
      const VectorXd x = f.state(t);
      // Policy on: the worker had ample time for the update asked at the previous state.
      if (policy && seq > 1) std::this_thread::sleep_for(std::chrono::milliseconds(150));
      f.send(seq, t, x);
      ASSERT_TRUE(f.reply(header, tau)) << "no reply to state " << seq;
      EXPECT_EQ(header.flags, 0) << "state " << seq << ", policy " << policy;
      if (policy && seq > 1) ref->update_gain(previous_t, previous_x);
      if (!policy) ref->update_gain(t, x);
      const VectorXd expected = reference_torques(*ref, *f.path, t, x);
      EXPECT_LE((tau - expected).norm(), 1e-12 * expected.norm())
          << "state " << seq << ", policy " << policy;
      previous_t = t;
      previous_x = x;
    }
    // A burst without waiting (policy on: some updates late, depending on the machine).
    long flagged = 0;
    for (std::uint32_t seq = 9; seq <= 60; ++seq) {
      const double t = 0.001 * seq;
      f.send(seq, t, f.state(t), seq == 60 ? kStateFinal : 0);
      ASSERT_TRUE(f.reply(header, tau));
      if (header.flags & kTorqueGainHeld) ++flagged;
    }
    thread.join();
    const ServerStatistics& st = server.statistics();
    const long skipped_by_ref = ref->diagnostics().gain_solves_skipped;
    EXPECT_GT(skipped_by_ref, 0) << "policy " << policy;  // the rule did keep solutions
    EXPECT_GT(st.gain_solves_skipped, 0) << "policy " << policy;
    EXPECT_LE(st.gain_solves_skipped, st.gain_updates);
    EXPECT_EQ(st.cycles, 60);
    EXPECT_EQ(flagged, st.late_gain_cycles + st.gain_failures);
    if (policy) {
      EXPECT_EQ(st.gain_updates + st.late_gain_cycles + st.gain_failures, st.cycles - 1);
    } else {
      EXPECT_EQ(st.gain_updates, 60);
      EXPECT_EQ(st.late_gain_cycles, 0);
    }
  }
}

TEST(ControllerServer, NegativeGainToleranceIsRefused) {
  Fixture f;
  ServerSettings s;
  s.gain_tolerance = -1e-3;
  try {
    ControllerServer server(f.robot, *f.path, ControllerSettings{}, s, f.server_socket);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("gain_tolerance must be >= 0, got -0.001"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cablerobot::realtime
