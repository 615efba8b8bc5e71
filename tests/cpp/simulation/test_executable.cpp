// cablerobot-run end to end: a scenario run writes the same samples as the library call,
// prints the summary and the compute-time statistics; bad arguments and files give a one-line
// message and a non-zero exit status (2), a failed simulation exit status 1.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/scenario.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "temp_path.hpp"

namespace cablerobot {
namespace {

struct ProcessRun {
  int status = -1;
  std::string output;  // stdout and stderr
};

ProcessRun run(const std::string& arguments) {
#ifdef CABLEROBOT_RUN_PATH
  const std::string command = std::string(CABLEROBOT_RUN_PATH) + " " + arguments + " 2>&1";
  ProcessRun result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  while (fgets(buffer.data(), buffer.size(), pipe) != nullptr) result.output += buffer.data();
  const int status = pclose(pipe);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
#else
  (void)arguments;
  return ProcessRun{};
#endif
}

#ifdef CABLEROBOT_RUN_PATH
#define REQUIRE_EXECUTABLE()
#else
#define REQUIRE_EXECUTABLE() \
  GTEST_SKIP() << "cablerobot-run is not built (CABLEROBOT_BUILD_APPS=OFF)"
#endif

const std::string kData = CABLEROBOT_TEST_DATA_DIR;

std::vector<std::vector<double>> read_csv(const std::string& path, std::string& header) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::getline(in, header);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) row.push_back(std::stod(field));
    rows.push_back(row);
  }
  return rows;
}

TEST(Executable, WritesTheLibrarysSamplesAndPrintsTheSummary) {
  REQUIRE_EXECUTABLE();
  const std::string out = unique_temp_path("run_short.csv");
  const ProcessRun r = run("dual_stage " + kData + "/scenario_short.toml --out " + out);
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* expected : {"controller sdre, timing continuous", "max_position_error",
                               "min_torque_margin", "min_tension", "min_cable_distance",
                               "per gain update", "per feedback evaluation", "median", "p99"})
    EXPECT_NE(r.output.find(expected), std::string::npos) << expected << "\n" << r.output;
  std::string header;
  const auto rows = read_csv(out, header);
  ASSERT_EQ(rows.size(), 26u);  // 0 .. 0.05 s every 2 ms

  // The same scenario through the library.
  const Robot robot = load_robot("dual_stage");
  const Scenario scenario = read_scenario_file(kData + "/scenario_short.toml", robot);
  const SimulationResult result = simulate(robot, *make_trajectory(robot, scenario.trajectory),
                                           scenario.controller, scenario.simulation);
  const Eigen::MatrixXd table = sample_table(result);
  ASSERT_EQ(table.rows(), 26);
  std::string names;
  for (const auto& name : sample_column_names(robot)) names += (names.empty() ? "" : ",") + name;
  EXPECT_EQ(header, names);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < table.rows(); ++i) {
    ASSERT_EQ(static_cast<Eigen::Index>(rows[i].size()), table.cols());
    for (Eigen::Index j = 0; j < table.cols(); ++j)
      worst = std::max(worst, std::abs(rows[i][j] - table(i, j)) / (1.0 + std::abs(table(i, j))));
  }
  EXPECT_LT(worst, 1e-12);  // 17 significant digits in the file
  std::remove(out.c_str());
}

TEST(Executable, RunsIntegralActionAndTheEstimatorAndPrintsTheirComputeTime) {
  REQUIRE_EXECUTABLE();
  const ProcessRun r = run("dual_stage " + kData + "/scenario_integral.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* expected :
       {"integral action on 3 coordinates (C.x, C.y, C.z), anti-windup conditional",
        "payload estimator (forgetting time 0.1 s): estimate", "CARE of 27 states",
        "per gain update", "median", "p99", "max"})
    EXPECT_NE(r.output.find(expected), std::string::npos) << expected << "\n" << r.output;
  // The estimate it prints is the library's.
  const Robot robot = load_robot("dual_stage");
  const Scenario scenario = read_scenario_file(kData + "/scenario_integral.toml", robot);
  const SimulationResult result = simulate(robot, *make_trajectory(robot, scenario.trajectory),
                                           scenario.controller, scenario.simulation);
  EXPECT_NEAR(result.controller.model_payload, 1.0, 0.01);
  char line[128];
  std::snprintf(line, sizeof line, "estimate %.6g kg", result.controller.model_payload);
  EXPECT_NE(r.output.find(line), std::string::npos) << line << "\n" << r.output;
}

TEST(Executable, SampledTrajectoryScenarioRuns) {
  REQUIRE_EXECUTABLE();
  const std::string out = unique_temp_path("run_samples.csv");
  const ProcessRun r =
      run("single_stage " + kData + "/scenario_samples.toml --out " + out + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output, "");  // --quiet
  std::string header;
  EXPECT_EQ(read_csv(out, header).size(), 201u);
  std::remove(out.c_str());
}

TEST(Executable, BadArgumentsAndFilesGiveAOneLineMessageAndStatus2) {
  REQUIRE_EXECUTABLE();
  const std::string scenario = kData + "/scenario_short.toml";
  auto expect_failure = [](const ProcessRun& r, int status, const std::string& expected) {
    EXPECT_EQ(r.status, status) << r.output;
    EXPECT_NE(r.output.find(expected), std::string::npos) << r.output;
  };
  expect_failure(run(""), 2, "expected ROBOT and SCENARIO");
  expect_failure(run("dual_stage " + scenario + " --bogus"), 2, "unknown option '--bogus'");
  expect_failure(run("dual_stage " + scenario + " --out"), 2, "--out needs a file name");
  const ProcessRun no_robot = run("no_such_robot " + scenario);
  expect_failure(no_robot, 2, "cablerobot-run: ");
  EXPECT_EQ(std::count(no_robot.output.begin(), no_robot.output.end(), '\n'), 1) << no_robot.output;
  expect_failure(run("dual_stage /nonexistent/scenario.toml"), 2,
                 "cannot read the scenario file (no such file)");
  // A directory, a FIFO or a device is refused as a scenario file like it is as a robot file.
  expect_failure(run("dual_stage " + kData), 2,
                 "cannot read the scenario file (it is a directory)");
  expect_failure(run("dual_stage /dev/zero"), 2,
                 "cannot read the scenario file (not a regular file)");
  const ProcessRun syntax = run("dual_stage " + kData + "/syntax_error.toml");
  EXPECT_EQ(syntax.status, 2) << syntax.output;
  expect_failure(run("dual_stage " + scenario + " --out /nonexistent/dir/out.csv"), 2,
                 "cannot write '/nonexistent/dir/out.csv'");
  // A scenario for another robot's size.
  expect_failure(
      run("dual_stage " + kData + "/scenario_samples.toml"), 2,
      "scenario_samples.toml:5: controller.kd: expected a number or 12 numbers, got 6 numbers");
}

TEST(Executable, FailedSimulationGivesStatus1) {
  REQUIRE_EXECUTABLE();
  const std::string path = unique_temp_path("run_unstable.toml");
  std::ofstream(path) << "duration = 0.01\n[payload]\nplant = 0.5\n[timing]\nmode = \"sampled\"\n"
                         "control_rate = 1000\n";
  const ProcessRun r = run("dual_stage " + path);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("unstable at 1000 Hz: spectral radius"), std::string::npos) << r.output;
  std::remove(path.c_str());
}

}  // namespace
}  // namespace cablerobot
