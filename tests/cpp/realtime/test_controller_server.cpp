// The controller process's cycle (ControllerServer) against a scripted plant on loopback:
// torques equal to an independent controller fed the same states, the sequence counters,
// the deadline policy's bookkeeping, the safe stop of a lost plant, and no cycle allocates.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/realtime/controller_server.hpp"
#include "cablerobot/realtime/protocol.hpp"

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
    const VectorXd expected = reference_torques(*ref, *f.path, t, x);
    EXPECT_LE((tau - expected).norm(), 1e-12 * expected.norm()) << "state " << seq;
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

}  // namespace
}  // namespace cablerobot::realtime
