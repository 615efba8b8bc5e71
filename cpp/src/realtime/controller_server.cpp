#include "cablerobot/realtime/controller_server.hpp"

#include <algorithm>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#include "cablerobot/base/format.hpp"
#include "cablerobot/control/sdre.hpp"
#include "cablerobot/realtime/protocol.hpp"

namespace cablerobot::realtime {

namespace {

using Clock = std::chrono::steady_clock;

double now_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

RiccatiFeedbackController& riccati(Controller& c) {
  auto* r = dynamic_cast<RiccatiFeedbackController*>(&c);
  if (r == nullptr)
    throw std::invalid_argument("ControllerServer fails: a state-dependent gain needs an SDRE");
  return *r;
}

}  // namespace

const char* to_string(StopReason reason) {
  switch (reason) {
    case StopReason::kPlantFinished:
      return "the plant finished";
    case StopReason::kPlantLost:
      return "the plant stopped sending";
    case StopReason::kNoPlant:
      return "no plant sent a state";
    case StopReason::kInterrupted:
      return "interrupted";
    case StopReason::kStatesRefused:
      return "the plant's states were refused";
  }
  return "unknown";
}

// The gain worker: a second controller that solves the gain from the latest state in its own
// thread. Shared members are guarded by `mutex`; the cycle holds it only to copy a state in
// or a gain out (no allocation: all buffers are sized at construction).
struct ControllerServer::Worker {
  std::unique_ptr<Controller> controller;
  std::mutex mutex;
  std::condition_variable wake;
  bool quit = false;
  bool pending = false;  // a request waits for the worker
  bool busy = false;     // the worker is solving
  Eigen::VectorXd request_x, solve_x;
  double request_t = 0.0;
  bool ready = false;   // a solved gain waits for the cycle
  bool failed = false;  // the last solve found no gain
  Eigen::MatrixXd gain;
  double solve_seconds = 0.0;
  std::string failure;
  // The ready gain kept the previous CARE solution (ServerSettings::gain_tolerance).
  bool skipped = false;
  std::thread thread;

  void loop() {
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      wake.wait(lock, [this] { return quit || pending; });
      if (quit) return;
      solve_x = request_x;
      const double t = request_t;
      pending = false;
      busy = true;
      lock.unlock();
      const double start = now_s();
      bool ok = true;
      std::string message;
      const long skips_before = controller->diagnostics().gain_solves_skipped;
      try {
        controller->update_gain(t, solve_x);
      } catch (const std::exception& error) {  // ControlError: no stabilising gain there
        ok = false;
        message = error.what();
      }
      const double seconds = now_s() - start;
      const bool kept = controller->diagnostics().gain_solves_skipped > skips_before;
      lock.lock();
      busy = false;
      solve_seconds = seconds;
      if (ok) {
        gain = riccati(*controller).gain();
        ready = true;
        skipped = kept;
      } else {
        failed = true;
        failure = std::move(message);
      }
    }
  }
};

ControllerServer::ControllerServer(const Robot& robot, const Trajectory& trajectory,
                                   const ControllerSettings& controller,
                                   const ServerSettings& settings, UdpSocket& socket)
    : robot_(robot),
      trajectory_(trajectory),
      settings_(settings),
      socket_(socket),
      controller_(make_controller(robot, controller)),
      desired_(robot.num_coordinates()),
      validator_(robot, trajectory.duration(), settings.max_time_step, settings.speed_factor),
      x_(Eigen::VectorXd::Zero(2 * robot.num_coordinates())),
      state_(Eigen::VectorXd::Zero(2 * robot.num_coordinates())),
      tau_(Eigen::VectorXd::Zero(robot.num_cables())),
      zero_n_(Eigen::VectorXd::Zero(robot.num_coordinates())),
      hold_tensions_(Eigen::VectorXd::Zero(robot.num_cables())),
      hold_model_(robot.make_workspace()) {
  if (!(settings.rate > 0.0) || !std::isfinite(settings.rate))
    throw std::invalid_argument("ControllerServer fails: rate must be > 0 Hz");
  if (!(settings.deadline >= 0.0) || !std::isfinite(settings.deadline))
    throw std::invalid_argument("ControllerServer fails: deadline must be >= 0 s");
  if (!(settings.plant_timeout > 0.0) || !(settings.first_state_timeout > 0.0))
    throw std::invalid_argument("ControllerServer fails: timeouts must be > 0 s");
  if (!(settings.gain_tolerance >= 0.0) || !std::isfinite(settings.gain_tolerance))
    throw std::invalid_argument("ControllerServer fails: gain_tolerance must be >= 0, got " +
                                format_number(settings.gain_tolerance));
  if (settings.max_refusals < 1)
    throw std::invalid_argument("ControllerServer fails: max_refusals must be >= 1, got " +
                                std::to_string(settings.max_refusals));
  if (trajectory.num_coordinates() != robot.num_coordinates())
    throw std::invalid_argument("ControllerServer fails: the trajectory has " +
                                std::to_string(trajectory.num_coordinates()) +
                                " coordinates, the robot " +
                                std::to_string(robot.num_coordinates()));
  if (2 * robot.num_coordinates() > kMaxValues || robot.num_cables() > kMaxValues)
    throw std::invalid_argument("ControllerServer fails: the robot is too large for a datagram");
  stats_.deadline_s = settings.deadline > 0.0 ? settings.deadline : 0.5 / settings.rate;

  // The first gain, at the start of the desired motion (before any cycle).
  const int n = robot.num_coordinates();
  trajectory.evaluate(0.0, desired_.X, desired_.Xd, desired_.Xdd);
  Eigen::VectorXd x0(2 * n);
  x0 << desired_.X, desired_.Xd;
  x_ = x0;  // the pose the safe torques hold before a state is accepted: the desired start
  GainUpdatePolicy policy;  // zero-order: a gain applies from the cycle after it is ready
  policy.reuse_tolerance = settings.gain_tolerance;
  controller_->set_gain_update_policy(policy);
  controller_->update_gain(0.0, x0);
  if (controller_->has_state_dependent_gain() && settings.deadline_policy) {
    worker_ = std::make_unique<Worker>();
    worker_->controller = make_controller(robot, controller);
    worker_->controller->set_gain_update_policy(policy);
    worker_->controller->update_gain(0.0, x0);  // the same warm start
    worker_->request_x = x0;
    worker_->solve_x = x0;
    worker_->gain = riccati(*controller_).gain();
    worker_->failure.reserve(512);
    worker_->thread = std::thread([w = worker_.get()] { w->loop(); });
  }
}

ControllerServer::~ControllerServer() {
  if (worker_) {
    {
      std::lock_guard<std::mutex> lock(worker_->mutex);
      worker_->quit = true;
    }
    worker_->wake.notify_one();
    worker_->thread.join();
  }
}

bool ControllerServer::serve_cycle(const sockaddr_in& from, const MessageHeader& header,
                                   double received, RefusalRecord& record) {
  std::uint16_t flags = 0;
  const double t = header.time;
  if (worker_) {
    // Take the gain solved since the last cycle, or keep the previous one (late).
    std::lock_guard<std::mutex> lock(worker_->mutex);
    if (worker_->ready) {
      riccati(*controller_).set_gain(worker_->gain);
      worker_->ready = false;
      ++stats_.gain_updates;
      if (worker_->skipped) ++stats_.gain_solves_skipped;
      gain_times_.add(worker_->solve_seconds);
    } else if (worker_->failed) {
      worker_->failed = false;
      ++stats_.gain_failures;
      stats_.last_failure = worker_->failure;  // rare path (no stabilising gain)
      flags |= kTorqueGainHeld;
    } else if (worker_->busy || worker_->pending) {
      ++stats_.late_gain_cycles;
      flags |= kTorqueGainHeld;
    }
  } else if (controller_->has_state_dependent_gain()) {
    // Deadline policy off: the gain of this state first, then the torques.
    const double start = now_s();
    try {
      const long skips_before = controller_->diagnostics().gain_solves_skipped;
      controller_->update_gain(t, state_);
      ++stats_.gain_updates;
      if (controller_->diagnostics().gain_solves_skipped > skips_before)
        ++stats_.gain_solves_skipped;
    } catch (const std::exception& error) {  // ControlError: the previous gain is kept
      ++stats_.gain_failures;
      stats_.last_failure = error.what();
      flags |= kTorqueGainHeld;
    }
    gain_times_.add(now_s() - start);
  }

  const auto failed = [&] {
    record.reason = Refusal::kController;
    record.sequence = header.sequence;
    record.time = t;
    record.index = -1;
    return false;
  };
  try {
    trajectory_.evaluate(t, desired_.X, desired_.Xd, desired_.Xdd);
    desired_.t = t;
    // Integral action / payload estimate: advanced once per cycle with the measured state (the
    // deadline policy's worker solves its gain with the initial model payload). dt >= 0: the
    // validator refuses a backward step.
    if (controller_->has_internal_state()) {
      controller_->advance(t, desired_, state_,
                           validator_.has_accepted() ? t - validator_.last_accepted_time() : 0.0);
    }
    controller_->torques(desired_, state_, tau_);
  } catch (const std::exception& error) {  // rare path: the model fails at this state
    stats_.last_controller_failure = error.what();
    return failed();
  }
  if (!tau_.allFinite()) {
    stats_.last_controller_failure = "the controller's torques are not finite";
    return failed();
  }
  guard(validator_.speeds(), flags);
  const std::size_t length = encode_message(kTorqueMagic, header.sequence, t, flags, tau_, out_);
  if (!socket_.send_to(out_.data(), length, from)) ++stats_.send_failures;
  const double elapsed = now_s() - received;
  cycle_times_.add(elapsed);
  if (elapsed > stats_.deadline_s) ++stats_.deadline_misses;
  ++stats_.cycles;
  validator_.accept(t);
  x_ = state_;
  stats_.last_time = t;

  if (worker_) {
    // Ask for the gain at this state, unless the worker is still on an older one.
    bool notify = false;
    {
      std::lock_guard<std::mutex> lock(worker_->mutex);
      if (!worker_->busy && !worker_->pending) {
        worker_->request_x = x_;
        worker_->request_t = t;
        worker_->pending = true;
        notify = true;
      }
    }
    if (notify) worker_->wake.notify_one();
  }
  return true;
}

void ControllerServer::guard(const Eigen::VectorXd& speeds, std::uint16_t& flags) {
  double excess = 0.0;
  const int replaced = validator_.limit(speeds, tau_, excess);
  if (replaced == 0) return;
  flags |= kTorqueLimited;
  ++stats_.limited_replies;
  stats_.limited_torques += replaced;
  stats_.largest_excess = std::max(stats_.largest_excess, excess);
}

void ControllerServer::safe_torques(bool report) {
  const int n = robot_.num_coordinates();
  if (settings_.safe_torques == SafeTorques::kHold) {
    // The static torques that hold the last accepted pose (X' = X'' = 0), by the workspace
    // path: nothing allocates unless the model fails.
    try {
      robot_.evaluate(x_.head(n), zero_n_, controller_->model_payload(), hold_model_);
      robot_.inverse_dynamics(hold_model_, zero_n_, hold_tensions_, tau_);
    } catch (const std::exception& error) {
      if (report)
        std::fprintf(stderr,
                     "cablerobot-controller: no holding torques at the last pose (%s): sending "
                     "zero torques instead\n",
                     error.what());
      tau_.setZero();
    }
  } else {
    tau_.setZero();
  }
}

bool ControllerServer::refuse(const sockaddr_in& to, const MessageHeader& header,
                              const RefusalRecord& record) {
  ++stats_.refused;
  ++stats_.refused_by[static_cast<std::size_t>(record.reason)];
  ++stats_.refused_in_a_row;
  stats_.last_refusal = record;
  const bool stop = stats_.refused_in_a_row >= settings_.max_refusals;
  std::uint16_t flags = kTorqueRefused | (stop ? kTorqueSafeStop : 0);
  safe_torques(stop);
  guard(validator_.accepted_speeds(), flags);
  const std::size_t length =
      encode_message(kTorqueMagic, header.sequence, header.time, flags, tau_, out_);
  if (!socket_.send_to(out_.data(), length, to)) ++stats_.send_failures;
  return stop;
}

void ControllerServer::safe_stop(const sockaddr_in* to) {
  if (to == nullptr) return;  // no plant ever sent a state: nothing measured, nobody to tell
  safe_torques(true);
  std::uint16_t flags = kTorqueSafeStop;
  guard(validator_.accepted_speeds(), flags);
  const std::size_t length =
      encode_message(kTorqueMagic, stats_.last_sequence, stats_.last_time, flags, tau_, out_);
  if (!socket_.send_to(out_.data(), length, *to)) ++stats_.send_failures;
}

StopReason ControllerServer::run(const std::atomic<bool>& stop, std::atomic<bool>* report) {
  const int states = 2 * robot_.num_coordinates();
  MessageHeader header;
  double last_state = now_s();
  for (;;) {
    if (stop.load()) {
      safe_stop(have_plant_ ? &plant_ : nullptr);
      return StopReason::kInterrupted;
    }
    const double timeout = have_plant_ ? settings_.plant_timeout : settings_.first_state_timeout;
    const double waited = now_s() - last_state;
    if (waited >= timeout) {
      safe_stop(have_plant_ ? &plant_ : nullptr);
      return have_plant_ ? StopReason::kPlantLost : StopReason::kNoPlant;
    }
    sockaddr_in from{};
    bool truncated = false;
    const long length = socket_.receive(in_.data(), in_.size(), std::min(0.05, timeout - waited),
                                        &from, &truncated);
    if (length < 0) continue;
    const double received = now_s();
    const DecodeStatus status = truncated
                                    ? DecodeStatus::kBadLength
                                    : decode_message(in_.data(), static_cast<std::size_t>(length),
                                                     kStateMagic, states, header, state_);
    if (status != DecodeStatus::kOk) {
      ++stats_.malformed;
      continue;
    }
    if (have_plant_ && header.sequence <= stats_.last_sequence) {
      ++stats_.out_of_order;  // old or repeated: its answer would come too late
      continue;
    }
    if (have_plant_ && header.sequence > stats_.last_sequence + 1)
      stats_.lost_states += header.sequence - stats_.last_sequence - 1;
    have_plant_ = true;
    plant_ = from;
    last_state = received;
    stats_.last_sequence = header.sequence;
    RefusalRecord record;
    if (validator_.check(header.sequence, header.time, state_, record) &&
        serve_cycle(from, header, received, record)) {
      stats_.refused_in_a_row = 0;
    } else if (refuse(from, header, record)) {
      return StopReason::kStatesRefused;  // the reply was the safe-stop message
    }
    if (report != nullptr && report->exchange(false)) print_statistics(stdout);
    if (header.flags & kStateFinal) return StopReason::kPlantFinished;
  }
}

void ControllerServer::print_statistics(std::FILE* out) const {
  const ServerStatistics& s = stats_;
  std::fprintf(out,
               "cycles %ld, deadline %.1f us: %ld missed; gain updates %ld, late (previous gain "
               "kept) %ld, failed %ld; states lost %ld, out of order %ld, malformed %ld; "
               "replies not sent %ld; states refused %ld; torques beyond the envelope %ld\n",
               s.cycles, s.deadline_s * 1e6, s.deadline_misses, s.gain_updates, s.late_gain_cycles,
               s.gain_failures, s.lost_states, s.out_of_order, s.malformed, s.send_failures,
               s.refused, s.limited_torques);
  if (settings_.gain_tolerance > 0.0)
    std::fprintf(out,
                 "gain updates that kept the previous CARE solution (gain tolerance %g): %ld\n",
                 settings_.gain_tolerance, s.gain_solves_skipped);
  std::fprintf(out, "refused (safe torques sent):");
  for (int k = 0; k < kRefusalKinds; ++k)
    std::fprintf(out, "%s %s %ld", k == 0 ? "" : ",", to_string(static_cast<Refusal>(k)),
                 s.refused_by[static_cast<std::size_t>(k)]);
  std::fprintf(out,
               "; replies with a torque replaced by its envelope bound %ld (largest excess "
               "%.3g N m)\n",
               s.limited_replies, s.largest_excess);
  if (s.refused > 0) std::fprintf(out, "last refusal: %s\n", describe_last_refusal().c_str());
  std::fprintf(out, "time [us]:          count      median       p99       max\n");
  std::fprintf(out, "  cycle          %10ld %11.1f %9.1f %9.1f\n", cycle_times_.count(),
               cycle_times_.quantile_us(0.5), cycle_times_.quantile_us(0.99),
               cycle_times_.max_us());
  std::fprintf(out, "  gain update    %10ld %11.1f %9.1f %9.1f\n", gain_times_.count(),
               gain_times_.quantile_us(0.5), gain_times_.quantile_us(0.99), gain_times_.max_us());
  std::fflush(out);
}

std::string ControllerServer::describe_last_refusal() const {
  const RefusalRecord& r = stats_.last_refusal;
  std::string text = "state #" + std::to_string(r.sequence) + " at t = " + format_number(r.time) +
                     " s: " + describe(r, validator_);
  if (r.reason == Refusal::kController && !stats_.last_controller_failure.empty())
    text += " (" + stats_.last_controller_failure + ")";
  return text;
}

}  // namespace cablerobot::realtime
