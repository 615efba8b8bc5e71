// Cost of one swivelling-pulley evaluation (SwivelPulley::evaluate: swivel, wrap, leave point,
// lengths, direction and the three derivatives) against one point-model segment (the length
// |p - A| and the unit direction, what a Jacobian row of the point model needs), in the same
// run: nanoseconds per call, median over batches of 1000 random cable points, and the ratio;
// and one elastic_catenary solve (a 4 mm steel rope over 6-14 m, 0-2 % slack).
//
//   cmake --build build/cpp --target bench_pulley && ./build/cpp/cpp/bench_pulley [--quick]
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "cablerobot/model/catenary.hpp"
#include "cablerobot/model/pulley.hpp"
#include "timing.hpp"

using cablerobot_bench::median;
using cablerobot_bench::now_us;
using namespace cablerobot;

int main(int argc, char** argv) {
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const SwivelPulley pulley(Eigen::Vector3d(2.0, 1.5, 2.0), Eigen::Vector3d::UnitZ(),
                            -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), 0.025);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  constexpr int kBatch = 1000;
  std::vector<Eigen::Vector3d> points(kBatch);
  for (Eigen::Vector3d& p : points) p = Eigen::Vector3d(1.5 * u(rng), 1.0 * u(rng), 1.0 + u(rng));
  std::vector<double> point_ns, pulley_ns;
  double sink = 0.0;
  for (int rep = 0; rep < (quick ? 20 : 400); ++rep) {
    double t0 = now_us();
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d v = p - pulley.entry_point();
      const double l = v.norm();
      const Eigen::Vector3d e = v / l;
      sink += l + e.x();
    }
    point_ns.push_back(1e3 * (now_us() - t0) / kBatch);
    t0 = now_us();
    for (const Eigen::Vector3d& p : points) {
      const PulleyKinematics k = pulley.evaluate(p);
      sink += k.length + k.direction.x() + k.dwrap_dp.x() + k.dswivel_dp.x();
    }
    pulley_ns.push_back(1e3 * (now_us() - t0) / kBatch);
  }
  const double point = median(point_ns), pul = median(pulley_ns);
  std::printf("one cable segment, median over %zu batches of %d points (sink %.3g):\n",
              point_ns.size(), kBatch, sink);
  std::printf("  point model (length, direction)      %7.1f ns\n", point);
  std::printf("  swivelling pulley (all, derivatives) %7.1f ns  (%.1f x point)\n", pul,
              pul / point);
  std::vector<double> cat_ns;
  std::vector<Eigen::Vector3d> spans(100);
  for (Eigen::Vector3d& s : spans) {
    s = Eigen::Vector3d(10.0 + 4.0 * u(rng), 3.0 * u(rng), 0.0);
    s.z() = std::hypot(s.x(), s.y()) * (1.0 + 0.01 * (1.0 + u(rng)));
  }
  for (int rep = 0; rep < (quick ? 3 : 50); ++rep) {
    const double t0 = now_us();
    for (const Eigen::Vector3d& s : spans)
      sink += elastic_catenary(s.x(), s.y(), s.z(), 1.5e6, 0.6).H;
    cat_ns.push_back(1e3 * (now_us() - t0) / static_cast<double>(spans.size()));
  }
  const double cat = median(cat_ns);
  std::printf("  elastic catenary solve               %7.1f ns  (%.1f x point)\n", cat,
              cat / point);
  return 0;
}
