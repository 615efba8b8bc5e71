#include "cablerobot/trajectory/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "cablerobot/base/format.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/text_file.hpp"

namespace cablerobot {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

void check_output_sizes(const char* who, int n, const Eigen::Ref<Eigen::VectorXd>& X,
                        const Eigen::Ref<Eigen::VectorXd>& Xd,
                        const Eigen::Ref<Eigen::VectorXd>& Xdd) {
  if (X.size() != n || Xd.size() != n || Xdd.size() != n)
    throw std::invalid_argument(std::string(who) + " fails: outputs have sizes " +
                                std::to_string(X.size()) + ", " + std::to_string(Xd.size()) + ", " +
                                std::to_string(Xdd.size()) + ", expected " + std::to_string(n));
}

}  // namespace

// ---- CirclePath ---------------------------------------------------------------------------

CirclePath::CirclePath(const CirclePathSettings& settings) : settings_(settings) {
  if (!(settings.duration > 0.0) || !std::isfinite(settings.duration))
    throw std::invalid_argument("paper_path fails: duration must be > 0 s, got " +
                                format_number(settings.duration));
  if (!(settings.radius >= 0.0) || !std::isfinite(settings.radius))
    throw std::invalid_argument("paper_path fails: radius must be >= 0 m, got " +
                                format_number(settings.radius));
  if (!settings.center.allFinite() || !std::isfinite(settings.rotation_amplitude))
    throw std::invalid_argument("paper_path fails: center and rotation must be finite");
}

void CirclePath::evaluate(double t, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                          Eigen::Ref<Eigen::VectorXd> Xdd) const {
  check_output_sizes("CirclePath::evaluate", 6, X, Xd, Xdd);
  const double T = settings_.duration;
  const double R = settings_.radius;
  // Accelerate over the first half, decelerate over the second: theta = 4 pi u^2 / T^2 with
  // u = t (first half) or u = t - T (second half), and y mirrored so that the turn goes on.
  // With `uniform`, theta = 2 pi t / T (one turn at constant speed).
  const bool first_half = settings_.uniform || t <= 0.5 * T;
  const double u = first_half ? t : t - T;
  const double sign = first_half ? 1.0 : -1.0;
  const double k = 4.0 * M_PI / (T * T);
  const double th = settings_.uniform ? 2.0 * M_PI * t / T : k * u * u;
  const double thd = settings_.uniform ? 2.0 * M_PI / T : 2.0 * k * u;
  const double thdd = settings_.uniform ? 0.0 : 2.0 * k;
  const double c = std::cos(th), s = std::sin(th);
  X.setZero();
  Xd.setZero();
  Xdd.setZero();
  X(0) = settings_.center(0) + R * c;
  Xd(0) = -R * s * thd;
  Xdd(0) = -R * (c * thd * thd + s * thdd);
  X(1) = settings_.center(1) + sign * R * s;
  Xd(1) = sign * R * c * thd;
  Xdd(1) = sign * R * (-s * thd * thd + c * thdd);
  X(2) = settings_.center(2);
  const double a = settings_.rotation_amplitude;
  if (a != 0.0) {
    const double w = 10.0 * M_PI / T;  // pi / 2 rad/s for T = 20 s (Eq. 29)
    X(3) = a * std::sin(w * t);
    Xd(3) = a * w * std::cos(w * t);
    Xdd(3) = -a * w * w * std::sin(w * t);
  }
}

// ---- FixedPose, FollowHorizontal ------------------------------------------------------------

FixedPose::FixedPose(const Vector6d& pose, double duration) : pose_(pose), duration_(duration) {
  if (!pose.allFinite()) throw std::invalid_argument("FixedPose fails: pose is not finite");
  if (!(duration > 0.0))
    throw std::invalid_argument("FixedPose fails: duration must be > 0 s, got " +
                                format_number(duration));
}

void FixedPose::evaluate(double, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                         Eigen::Ref<Eigen::VectorXd> Xdd) const {
  check_output_sizes("FixedPose::evaluate", 6, X, Xd, Xdd);
  X = pose_;
  Xd.setZero();
  Xdd.setZero();
}

FollowHorizontal::FollowHorizontal(TrajectoryPtr leader, double scale,
                                   const Eigen::Vector3d& offset)
    : leader_(std::move(leader)), scale_(scale), offset_(offset) {
  if (!leader_ || leader_->num_coordinates() != 6)
    throw std::invalid_argument(
        "FollowHorizontal fails: the leader must be a 6-coordinate (one body) trajectory");
  if (!std::isfinite(scale) || !offset.allFinite())
    throw std::invalid_argument("FollowHorizontal fails: scale and offset must be finite");
}

void FollowHorizontal::evaluate(double t, Eigen::Ref<Eigen::VectorXd> X,
                                Eigen::Ref<Eigen::VectorXd> Xd,
                                Eigen::Ref<Eigen::VectorXd> Xdd) const {
  check_output_sizes("FollowHorizontal::evaluate", 6, X, Xd, Xdd);
  Vector6d lx, lxd, lxdd;
  leader_->evaluate(t, lx, lxd, lxdd);
  X.setZero();
  Xd.setZero();
  Xdd.setZero();
  for (int i = 0; i < 2; ++i) {
    X(i) = scale_ * lx(i) + offset_(i);
    Xd(i) = scale_ * lxd(i);
    Xdd(i) = scale_ * lxdd(i);
  }
  X(2) = offset_(2);
}

// ---- StackedTrajectory ----------------------------------------------------------------------

StackedTrajectory::StackedTrajectory(std::vector<TrajectoryPtr> parts) : parts_(std::move(parts)) {
  if (parts_.empty()) throw std::invalid_argument("StackedTrajectory fails: no parts");
  for (const auto& part : parts_) {
    if (!part) throw std::invalid_argument("StackedTrajectory fails: a part is null");
    num_coordinates_ += part->num_coordinates();
  }
}

double StackedTrajectory::duration() const {
  double d = parts_.front()->duration();
  for (const auto& part : parts_) d = std::min(d, part->duration());
  return d;
}

void StackedTrajectory::evaluate(double t, Eigen::Ref<Eigen::VectorXd> X,
                                 Eigen::Ref<Eigen::VectorXd> Xd,
                                 Eigen::Ref<Eigen::VectorXd> Xdd) const {
  check_output_sizes("StackedTrajectory::evaluate", num_coordinates_, X, Xd, Xdd);
  int start = 0;
  for (const auto& part : parts_) {
    const int k = part->num_coordinates();
    part->evaluate(t, X.segment(start, k), Xd.segment(start, k), Xdd.segment(start, k));
    start += k;
  }
}

std::vector<double> StackedTrajectory::breakpoints() const {
  std::vector<double> all;
  for (const auto& part : parts_) {
    const auto b = part->breakpoints();
    all.insert(all.end(), b.begin(), b.end());
  }
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  return all;
}

// ---- SplineTrajectory -----------------------------------------------------------------------

SplineBoundary parse_spline_boundary(const std::string& name) {
  if (name == "natural") return SplineBoundary::kNatural;
  if (name == "clamped") return SplineBoundary::kClamped;
  throw std::invalid_argument(
      "SampledTrajectory fails: boundary must be 'natural' or "
      "'clamped', got '" +
      name + "'");
}

SplineTrajectory::SplineTrajectory(const Eigen::Ref<const Eigen::VectorXd>& t,
                                   const Eigen::Ref<const Eigen::MatrixXd>& X,
                                   SplineBoundary boundary)
    : times_(t), values_(X) {
  const Eigen::Index N = t.size();
  if (N < 2)
    throw std::invalid_argument("SampledTrajectory fails: t needs at least 2 samples, got " +
                                std::to_string(N));
  if (X.rows() != N)
    throw std::invalid_argument("SampledTrajectory fails: X has " + std::to_string(X.rows()) +
                                " rows, expected one per time sample (" + std::to_string(N) + ")");
  if (X.cols() < 1) throw std::invalid_argument("SampledTrajectory fails: X has no columns");
  if (!t.allFinite() || !X.allFinite())
    throw std::invalid_argument("SampledTrajectory fails: t and X must be finite");
  if (t(0) != 0.0)
    throw std::invalid_argument(
        "SampledTrajectory fails: t must start at 0 (the start of the "
        "run), got t[0] = " +
        format_number(t(0)));
  for (Eigen::Index i = 1; i < N; ++i)
    if (!(t(i) > t(i - 1)))
      throw std::invalid_argument(
          "SampledTrajectory fails: t must be strictly increasing, "
          "but t[" +
          std::to_string(i) + "] = " + format_number(t(i)) + " <= t[" + std::to_string(i - 1) +
          "] = " + format_number(t(i - 1)));

  // Second derivatives m_k at the knots from the tridiagonal continuity equations
  //   h_{k-1} m_{k-1} + 2 (h_{k-1} + h_k) m_k + h_k m_{k+1} = 6 (d_k - d_{k-1}),
  // d_k = (y_{k+1} - y_k) / h_k; natural: m_0 = m_N = 0; clamped (y' = 0 at the ends):
  //   2 h_0 m_0 + h_0 m_1 = 6 d_0,  h_{N-1} m_{N-2} + 2 h_{N-1} m_{N-1} = -6 d_{N-1}.
  // Solved by the Thomas algorithm (the matrix is strictly diagonally dominant).
  const Eigen::Index n = X.cols();
  second_diffs_ = Eigen::MatrixXd::Zero(N, n);
  Eigen::VectorXd h = t.tail(N - 1) - t.head(N - 1);
  Eigen::VectorXd lower = Eigen::VectorXd::Zero(N), diag = Eigen::VectorXd::Zero(N),
                  upper = Eigen::VectorXd::Zero(N);
  for (Eigen::Index k = 1; k + 1 < N; ++k) {
    lower(k) = h(k - 1);
    diag(k) = 2.0 * (h(k - 1) + h(k));
    upper(k) = h(k);
  }
  if (boundary == SplineBoundary::kNatural) {
    diag(0) = diag(N - 1) = 1.0;
  } else {
    diag(0) = 2.0 * h(0);
    upper(0) = h(0);
    lower(N - 1) = h(N - 2);
    diag(N - 1) = 2.0 * h(N - 2);
  }
  // Forward elimination once (the matrix is the same for every coordinate).
  Eigen::VectorXd c_prime(N), denom(N);
  denom(0) = diag(0);
  c_prime(0) = upper(0) / denom(0);
  for (Eigen::Index k = 1; k < N; ++k) {
    denom(k) = diag(k) - lower(k) * c_prime(k - 1);
    c_prime(k) = upper(k) / denom(k);
  }
  Eigen::VectorXd rhs(N), d_prime(N);
  for (Eigen::Index j = 0; j < n; ++j) {
    rhs.setZero();
    for (Eigen::Index k = 1; k + 1 < N; ++k)
      rhs(k) = 6.0 * ((X(k + 1, j) - X(k, j)) / h(k) - (X(k, j) - X(k - 1, j)) / h(k - 1));
    if (boundary == SplineBoundary::kClamped) {
      rhs(0) = 6.0 * (X(1, j) - X(0, j)) / h(0);
      rhs(N - 1) = -6.0 * (X(N - 1, j) - X(N - 2, j)) / h(N - 2);
    }
    d_prime(0) = rhs(0) / denom(0);
    for (Eigen::Index k = 1; k < N; ++k)
      d_prime(k) = (rhs(k) - lower(k) * d_prime(k - 1)) / denom(k);
    second_diffs_(N - 1, j) = d_prime(N - 1);
    for (Eigen::Index k = N - 2; k >= 0; --k)
      second_diffs_(k, j) = d_prime(k) - c_prime(k) * second_diffs_(k + 1, j);
  }
}

void SplineTrajectory::evaluate(double t, Eigen::Ref<Eigen::VectorXd> X,
                                Eigen::Ref<Eigen::VectorXd> Xd,
                                Eigen::Ref<Eigen::VectorXd> Xdd) const {
  const Eigen::Index n = values_.cols();
  check_output_sizes("SampledTrajectory::evaluate", static_cast<int>(n), X, Xd, Xdd);
  const Eigen::Index N = times_.size();
  // Interval k with t_k <= t < t_{k+1}, the end intervals extended outside [t_0, t_N].
  const double* begin = times_.data();
  Eigen::Index k = std::upper_bound(begin, begin + N, t) - begin - 1;
  k = std::min<Eigen::Index>(std::max<Eigen::Index>(k, 0), N - 2);
  const double h = times_(k + 1) - times_(k);
  const double a = (times_(k + 1) - t) / h;
  const double b = (t - times_(k)) / h;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double y0 = values_(k, j), y1 = values_(k + 1, j);
    const double m0 = second_diffs_(k, j), m1 = second_diffs_(k + 1, j);
    X(j) = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
    Xd(j) = (y1 - y0) / h + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
    Xdd(j) = a * m0 + b * m1;
  }
}

std::shared_ptr<SplineTrajectory> read_trajectory_csv(const std::string& path,
                                                      SplineBoundary boundary) {
  std::istringstream in;
  try {
    in.str(read_text_file(path, "trajectory file", kMaxCsvFileBytes));
  } catch (const std::invalid_argument& error) {
    throw std::invalid_argument(std::string("read_trajectory_csv fails: ") + error.what());
  }
  std::vector<std::vector<double>> rows;
  std::string line;
  int line_number = 0;
  bool seen_data_or_header = false;
  while (std::getline(in, line)) {
    ++line_number;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<double> row;
    std::stringstream fields(line);
    std::string field;
    bool numeric = true;
    while (std::getline(fields, field, ',')) {
      const auto b = field.find_first_not_of(" \t\r");
      const auto e = field.find_last_not_of(" \t\r");
      const std::string trimmed = (b == std::string::npos) ? "" : field.substr(b, e - b + 1);
      try {
        std::size_t used = 0;
        const double v = std::stod(trimmed, &used);
        if (used != trimmed.size()) throw std::invalid_argument("trailing characters");
        row.push_back(v);
      } catch (const std::exception&) {
        numeric = false;
        if (seen_data_or_header)
          throw std::invalid_argument("read_trajectory_csv fails: " + path + ":" +
                                      std::to_string(line_number) + ": '" + trimmed +
                                      "' is not a number");
        break;
      }
    }
    const bool header = !numeric && !seen_data_or_header;
    seen_data_or_header = true;
    if (header) continue;
    if (!rows.empty() && row.size() != rows.front().size())
      throw std::invalid_argument("read_trajectory_csv fails: " + path + ":" +
                                  std::to_string(line_number) + ": " + std::to_string(row.size()) +
                                  " columns, expected " + std::to_string(rows.front().size()));
    rows.push_back(std::move(row));
  }
  if (rows.size() < 2 || rows.front().size() < 2)
    throw std::invalid_argument("read_trajectory_csv fails: " + path +
                                ": expected at least 2 rows of 't, X_1, ..., X_n'");
  const Eigen::Index N = static_cast<Eigen::Index>(rows.size());
  const Eigen::Index n = static_cast<Eigen::Index>(rows.front().size()) - 1;
  Eigen::VectorXd t(N);
  Eigen::MatrixXd X(N, n);
  for (Eigen::Index i = 0; i < N; ++i) {
    t(i) = rows[i][0];
    for (Eigen::Index j = 0; j < n; ++j) X(i, j) = rows[i][j + 1];
  }
  try {
    return std::make_shared<SplineTrajectory>(t, X, boundary);
  } catch (const std::invalid_argument& error) {
    throw std::invalid_argument("read_trajectory_csv fails: " + path + ": " + error.what());
  }
}

// ---- the paper's path -----------------------------------------------------------------------

MiddleMotion parse_middle_motion(const std::string& name) {
  if (name == "fixed") return MiddleMotion::kFixed;
  if (name == "follow") return MiddleMotion::kFollow;
  if (name == "user") return MiddleMotion::kUser;
  throw std::invalid_argument(
      "paper_path fails: middle must be 'fixed', 'follow' or a "
      "trajectory of the middle platform, got '" +
      name + "'");
}

TrajectoryPtr make_paper_path(const Robot& robot, const PaperPathSettings& settings) {
  CirclePathSettings circle;
  circle.radius = settings.radius;
  circle.center = settings.center;
  circle.duration = settings.duration;
  circle.rotation_amplitude = settings.rotation ? 0.03 : 0.0;
  circle.uniform = settings.uniform;
  auto end_effector = std::make_shared<CirclePath>(circle);
  const int bodies = robot.num_bodies();
  if (bodies == 1) return end_effector;
  if (bodies != 2)
    throw std::invalid_argument(
        "paper_path fails: the paper's path is defined for robots with "
        "1 or 2 moving bodies, robot '" +
        robot.description().name + "' has " + std::to_string(bodies));
  if (!settings.middle_offset.allFinite() || !std::isfinite(settings.middle_scale))
    throw std::invalid_argument("paper_path fails: middle_offset and middle_scale must be finite");
  TrajectoryPtr middle;
  switch (settings.middle) {
    case MiddleMotion::kFixed: {
      Vector6d pose = Vector6d::Zero();
      pose.head<3>() = settings.middle_offset;
      middle = std::make_shared<FixedPose>(pose, settings.duration);
      break;
    }
    case MiddleMotion::kFollow:
      middle = std::make_shared<FollowHorizontal>(end_effector, settings.middle_scale,
                                                  settings.middle_offset);
      break;
    case MiddleMotion::kUser:
      if (!settings.middle_trajectory || settings.middle_trajectory->num_coordinates() != 6)
        throw std::invalid_argument(
            "paper_path fails: a user middle trajectory must give the "
            "6 coordinates of the middle platform");
      middle = settings.middle_trajectory;
      break;
  }
  const int ee = robot.description().end_effector;
  std::vector<TrajectoryPtr> parts(2);
  parts[ee] = end_effector;
  parts[1 - ee] = middle;
  return std::make_shared<StackedTrajectory>(parts);
}

}  // namespace cablerobot
