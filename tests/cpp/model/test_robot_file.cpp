// Robot files: what a valid file means, and every kind of bad file gets a RobotFileError
// that names the file, the line, the field, what was expected and what came.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include <string>
#include <vector>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/model/text_file.hpp"
#include "temp_path.hpp"

namespace cablerobot {
namespace {

// A small valid robot using every feature of the format; tests/python/test_robot_file.py
// reads the same file.
const std::string kBase =
    read_text_file(CABLEROBOT_TEST_DATA_DIR "/demo_robot.toml", "test robot", kMaxConfigFileBytes);

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("test text lacks: " + from);
  return text.replace(at, from.size(), to);
}

void expect_error(const std::string& text, const std::vector<std::string>& parts) {
  try {
    parse_robot_toml(text, "my_robot.toml");
    ADD_FAILURE() << "no error for a file expected to fail with: " << parts.front();
  } catch (const RobotFileError& e) {
    for (const auto& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "message: " << e.what() << "\nlacks: " << part;
    }
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

TEST(RobotFile, ValidFileMeansWhatItSays) {
  const RobotDescription d = parse_robot_toml(kBase, "demo.toml");
  EXPECT_EQ(d.name, "demo");
  EXPECT_EQ(d.source, "demo.toml");
  EXPECT_EQ(d.description, "two bodies");
  EXPECT_EQ(d.toml, kBase);
  EXPECT_EQ(d.gravity, Eigen::Vector3d(0, 0, -9.8));
  ASSERT_EQ(d.bodies.size(), 2u);
  EXPECT_EQ(d.bodies[1].mass, 2.0);  // integers are numbers
  EXPECT_EQ(d.bodies[1].inertia(0, 1), 0.0005);
  EXPECT_EQ(d.bodies[0].inertia,
            Eigen::Vector3d(0.001, 0.001, 0.0015).asDiagonal().toDenseMatrix());
  EXPECT_DOUBLE_EQ(d.bodies[1].home[4], 0.1);
  ASSERT_EQ(d.cables.size(), 3u);
  const Cable& two = d.cables[1];
  ASSERT_EQ(two.route.size(), 3u);
  EXPECT_EQ(two.route[0].body, kGround);
  EXPECT_EQ(two.route[1].body, 1);
  EXPECT_EQ(two.route[2].body, 0);
  EXPECT_EQ(two.route[1].label, "Ctop");
  // A2: default step 360/3 from 0 deg; B2: 30 + 120 deg with z = 0.01
  EXPECT_NEAR(two.route[0].position.x(), std::cos(2 * M_PI / 3), 1e-15);
  EXPECT_NEAR(two.route[0].position.y(), std::sin(2 * M_PI / 3), 1e-15);
  EXPECT_NEAR(two.route[2].position.x(), 0.1 * std::cos(150 * M_PI / 180), 1e-15);
  EXPECT_EQ(two.route[2].position.z(), 0.01);
  // per-cable motor override of one field, the rest from [motor]
  EXPECT_EQ(two.motor.drum_radius, 0.01);
  EXPECT_EQ(two.motor.rotor_inertia, 0.001);
  EXPECT_EQ(d.cables[0].motor.drum_radius, 0.02);
  EXPECT_EQ(d.limits.min_tension, 1.5);
  EXPECT_EQ(d.limits.min_cable_distance, 0.002);  // default
  EXPECT_EQ(d.limits.max_tracking_error, 0.002);
  EXPECT_EQ(d.payload.body, 1);
  EXPECT_EQ(d.end_effector, 1);
  EXPECT_EQ(d.payload.inertia_per_kg(2, 2), 0.02);
  const Robot robot(d);
  EXPECT_EQ(robot.num_coordinates(), 12);
}

TEST(RobotFile, OptionalTablesHaveDefaults) {
  const RobotDescription d = read_robot_file(CABLEROBOT_TEST_DATA_DIR "/free_body.toml");
  EXPECT_TRUE(d.cables.empty());
  EXPECT_EQ(d.gravity, Eigen::Vector3d::Zero());
  EXPECT_EQ(d.payload.body, 0);  // the last body
  EXPECT_EQ(d.limits.min_tension, 0.0);
  EXPECT_EQ(d.limits.max_tracking_error, 0.001);
  const Robot robot(d);
  EXPECT_EQ(robot.num_cables(), 0);
  const Robot again = load_robot(CABLEROBOT_TEST_DATA_DIR "/free_body.toml");
  EXPECT_EQ(again.description().name, "free_body");
}

TEST(RobotFile, BuiltInRobots) {
  EXPECT_EQ(builtin_robot_names(), (std::vector<std::string>{"camera4", "cogiro", "dual_stage",
                                                             "planar4", "single_stage"}));
  const Robot dual = load_robot("dual_stage");
  EXPECT_EQ(dual.description().source, "built-in robot 'dual_stage'");
  EXPECT_EQ(dual.num_cables(), 12);
  EXPECT_EQ(dual.description().cables[7].route[1].label, "C1");
  EXPECT_EQ(dual.description().bodies[1].mass, 1.09);
  EXPECT_EQ(dual.description().cables[11].motor.stall_torque, 0.3);
  EXPECT_EQ(load_robot("single_stage").num_cables(), 6);
  EXPECT_THROW(builtin_robot_toml("triple_stage"), std::invalid_argument);
}

// Issue 9, item 2: a ring's count was unbounded (1e8 points took 2.2 GB, 2^63 - 1 grew a
// process to 23 GB); every count and magnitude a file asks for is bounded, and says so.
TEST(RobotFile, CountsAndMagnitudesAreBounded) {
  expect_error(replaced(kBase, "count = 3\nradius = 1.0", "count = 100000000\nradius = 1.0"),
               {"rings[0].count: expected an integer from 1 to 1024, got the integer 100000000"});
  expect_error(
      replaced(kBase, "count = 3\nradius = 1.0", "count = 9223372036854775807\nradius = 1.0"),
      {"rings[0].count: expected an integer from 1 to 1024"});
  // Five rings of 1000 points pass the per-ring bound, not the bound on all points.
  std::string rings;
  for (int i = 0; i < 5; ++i)
    rings += "[[rings]]\nbody = \"ground\"\nprefix = \"R" + std::to_string(i) +
             "_\"\ncount = 1000\nradius = 1.0\n\n";
  expect_error(replaced(kBase, "[[points]]", rings + "[[points]]"),
               {"expected at most 4096 named points in all"});
  std::string bodies;
  for (int i = 0; i < 32; ++i)
    bodies +=
        "[[bodies]]\nname = \"X" + std::to_string(i) + "\"\nmass = 1\ninertia = [1, 1, 1]\n\n";
  expect_error(replaced(kBase, "[[rings]]", bodies + "[[rings]]"),
               {"bodies: expected at most 32 entries, got 34"});
  std::string cables;
  for (int i = 0; i < 255; ++i)
    cables += "[[cables]]\nname = \"k" + std::to_string(i) + "\"\nroute = [\"A1\", \"B1\"]\n\n";
  expect_error(replaced(kBase, "[limits]", cables + "[limits]"),
               {"cables: expected at most 256 entries, got 258"});
  std::string route = "\"A1\"";
  for (int i = 0; i < 64; ++i) route += i % 2 ? ", \"B1\"" : ", \"Ctop\"";
  expect_error(replaced(kBase, "route = [\"A1\", \"B1\"]", "route = [" + route + "]"),
               {"cables 'one'.route: expected at most 64 waypoints, got 65"});
  // Magnitudes no later call can use.
  expect_error(replaced(kBase, "gravity = [0.0, 0.0, -9.8]", "gravity = [0.0, 0.0, -1e308]"),
               {"gravity[2]: expected a magnitude of at most 1e+06 m/s^2, got -1e+308"});
  expect_error(replaced(kBase, "mass = 0.5", "mass = 1e-300"),
               {"bodies 'B'.mass: expected at least 1e-12 kg, got 1e-300"});
}

// Issue 9, item 2: /dev/zero was read until memory ran out, a FIFO blocked forever.
TEST(RobotFile, OnlyRegularFilesOfBoundedSizeAreRead) {
  const auto message = [](const std::string& path) {
    try {
      read_robot_file(path);
    } catch (const RobotFileError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("/dev/zero"), "/dev/zero: cannot read the robot file (not a regular file)");
  const std::string fifo = unique_temp_path("robot_fifo");
  ::unlink(fifo.c_str());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(message(fifo), fifo + ": cannot read the robot file (not a regular file)");
  ::unlink(fifo.c_str());
  const std::string big = unique_temp_path("big_robot.toml");
  {
    std::ofstream out(big, std::ios::binary);
    out << "name = \"big\"\n# " << std::string(kMaxConfigFileBytes, 'x') << "\n";
  }
  EXPECT_NE(message(big).find("bytes, more than the limit of 1048576 bytes"), std::string::npos)
      << message(big);
  std::remove(big.c_str());
}

TEST(RobotFile, FilesThatCannotBeRead) {
  expect_error("", {"my_robot.toml", "name: missing"});
  try {
    read_robot_file("/nonexistent/robot.toml");
    FAIL();
  } catch (const RobotFileError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/robot.toml: cannot read the robot file (no such file)");
  }
  EXPECT_THROW(read_robot_file(CABLEROBOT_TEST_DATA_DIR), RobotFileError);
  try {
    load_robot("dual_stag");
    FAIL();
  } catch (const RobotFileError& e) {
    EXPECT_NE(
        std::string(e.what()).find("'dual_stag' is neither a built-in robot (camera4, cogiro, "
                                   "dual_stage, planar4, single_stage) nor an existing "
                                   "robot file"),
        std::string::npos)
        << e.what();
  }
}

TEST(RobotFile, SyntaxErrorNamesFileAndLine) {
  try {
    read_robot_file(CABLEROBOT_TEST_DATA_DIR "/syntax_error.toml");
    FAIL();
  } catch (const RobotFileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("syntax_error.toml:7:"), std::string::npos) << what;
    EXPECT_NE(what.find("TOML syntax error"), std::string::npos) << what;
  }
  expect_error(replaced(kBase, "mass = 0.5", "mass = = 0.5"),
               {"my_robot.toml:7:", "TOML syntax error"});
}

TEST(RobotFile, UnknownKeysAreTyposNotIgnored) {
  expect_error(replaced(kBase, "[limits]", "[limitz]"),
               {"my_robot.toml:", "limitz: unknown key; did you mean 'limits'?"});
  expect_error(replaced(kBase, "mass = 0.5", "mas = 0.5"),
               {"my_robot.toml:7: bodies 'B'.mas: unknown key; did you mean 'mass'?",
                "allowed here: name, mass, inertia, home"});
  expect_error(replaced(kBase, "damping = 0.02", "dampling = 0.02"),
               {"motor.dampling: unknown key; did you mean 'damping'?"});
  expect_error(replaced(kBase, "start_deg = 30.0", "start = 30.0"),
               {"rings[1].start: unknown key"});
  expect_error(replaced(kBase, "[cables.motor]\ndrum_radius", "[cables.motor]\nradius"),
               {"cables 'two'.motor.radius: unknown key"});
}

TEST(RobotFile, MissingFieldsAndWrongTypes) {
  expect_error(replaced(kBase, "mass = 0.5\n", ""),
               {"my_robot.toml:5: bodies 'B'.mass: missing (expected a positive number (kg))"});
  expect_error(replaced(kBase, "route = [\"A3\", \"B3\"]\n", ""),
               {"cables 'three'.route: missing"});
  expect_error(replaced(kBase, "name = \"demo\"\n", ""), {"name: missing"});
  expect_error("name = \"x\"\n",
               {"my_robot.toml:1: bodies: missing (expected at least one [[bodies]]"});
  expect_error(replaced(kBase, "mass = 0.5", "mass = \"heavy\""),
               {"bodies 'B'.mass: expected a positive number (kg), got the string \"heavy\""});
  expect_error(replaced(kBase, "mass = 0.5", "mass = true"),
               {"bodies 'B'.mass: expected a positive number (kg), got the boolean true"});
  expect_error(replaced(kBase, "route = [\"A3\", \"B3\"]", "route = \"A3 B3\""),
               {"cables 'three'.route: expected an array of at least two point names, got the "
                "string \"A3 B3\""});
  expect_error(replaced(kBase, "route = [\"A3\", \"B3\"]", "route = [\"A3\", 3]"),
               {"cables 'three'.route[1]: expected a string, got the integer 3"});
  expect_error(replaced(kBase, "name = \"three\"", "name = 3"),
               {"cables[2].name: expected a string, got the integer 3"});
  expect_error(replaced(kBase, "home = [0.0, 0.0, -0.2, 0.0, 0.0, 0.0]", "home = [0.0, 0.0, -0.2]"),
               {"bodies 'B'.home: expected an array of 6 numbers", "got an array of 3 elements"});
  expect_error(replaced(kBase, "gravity = [0.0, 0.0, -9.8]", "gravity = -9.8"),
               {"gravity: expected an array of 3 numbers (m/s^2), got the number -9.8"});
  expect_error(replaced(kBase, "count = 3\nradius = 1.0", "count = 2.5\nradius = 1.0"),
               {"rings[0].count: expected an integer from 1 to 1024, got the number 2.5"});
  expect_error(
      replaced(replaced(kBase, "[limits]\nmin_tension = 1.5\nmax_tracking_error = 0.002\n", ""),
               "description = \"two bodies\"", "limits = 3"),
      {"my_robot.toml:2: limits: expected a table ([limits]), got the integer 3"});
  // without a default [motor], every cable needs every field
  std::string no_default = replaced(kBase,
                                    "[motor]\ndrum_radius = 0.02\nrotor_inertia = 0.001\n"
                                    "damping = 0.02\nstall_torque = 0.5\nfree_speed = 40.0\n",
                                    "");
  expect_error(no_default, {"cables 'one'.motor: missing (expected a [cables.motor] table or a "
                            "default [motor] table)"});
  expect_error(replaced(kBase, "stall_torque = 0.5\n", ""), {"motor.stall_torque: missing"});
}

TEST(RobotFile, BadNumbers) {
  expect_error(replaced(kBase, "mass = 0.5", "mass = -0.5"),
               {"my_robot.toml:7: bodies 'B'.mass: expected a positive number (kg), got -0.5"});
  expect_error(replaced(kBase, "mass = 2", "mass = 0"),
               {"bodies 'C'.mass: expected a positive number (kg), got 0"});
  expect_error(replaced(kBase, "mass = 0.5", "mass = nan"),
               {"bodies 'B'.mass: expected a finite number, got the number nan"});
  expect_error(replaced(kBase, "radius = 0.1", "radius = inf"),
               {"rings[1].radius: expected a finite number, got the number inf"});
  expect_error(replaced(kBase, "position = [0.0, 0.0, 0.05]", "position = [0.0, -nan, 0.05]"),
               {"points 'Ctop'.position[1]: expected a finite number"});
  expect_error(replaced(kBase, "home = [0.0, 0.0, -0.2, 0.0, 0.0, 0.0]",
                        "home = [0.0, 0.0, -0.2, 0.0, 1.5707963267948966, 0.0]"),
               {"bodies 'B'.home[4]: expected a pitch theta away from +-pi/2"});
  expect_error(replaced(kBase, "drum_radius = 0.02", "drum_radius = 0.0"),
               {"motor.drum_radius: expected a positive number (m), got 0"});
  expect_error(
      replaced(kBase, "[cables.motor]\ndrum_radius = 0.01", "[cables.motor]\ndrum_radius = -0.01"),
      {"cables 'two'.motor.drum_radius: expected a positive number (m), got -0.01"});
  expect_error(replaced(kBase, "damping = 0.02", "damping = -0.02"),
               {"motor.damping: expected a number >= 0 (N m s/rad), got -0.02"});
  expect_error(replaced(kBase, "min_tension = 1.5", "min_tension = -1.5"),
               {"limits.min_tension: expected a number >= 0 (N), got -1.5"});
  expect_error(replaced(kBase, "max_tracking_error = 0.002", "max_tracking_error = 0.0"),
               {"limits.max_tracking_error: expected a positive number (m), got 0"});
}

TEST(RobotFile, InertiaMustBeAPhysicalTensor) {
  const std::string diag = "inertia = [0.001, 0.001, 0.0015]";
  expect_error(replaced(kBase, diag, "inertia = [0.001, -0.001, 0.0015]"),
               {"bodies 'B'.inertia[1]: expected a positive number (kg m^2), got -0.001"});
  expect_error(replaced(kBase, diag,
                        "inertia = [[0.001, 0.0002, 0.0], [0.0, 0.001, 0.0], [0.0, 0.0, 0.0015]]"),
               {"bodies 'B'.inertia: expected a symmetric matrix"});
  expect_error(replaced(kBase, diag,
                        "inertia = [[0.001, 0.002, 0.0], [0.002, 0.001, 0.0], [0.0, 0.0, 0.0015]]"),
               {"bodies 'B'.inertia: expected a symmetric positive definite inertia, got principal "
                "moments -0.001"});
  expect_error(replaced(kBase, diag, "inertia = [0.001, 0.001, 0.003]"),
               {"bodies 'B'.inertia: expected principal moments obeying the triangle inequality"});
  expect_error(replaced(kBase, diag, "inertia = [0.001, 0.001]"),
               {"bodies 'B'.inertia: expected 3 numbers (the diagonal) or a 3x3 array",
                "got an array of 2 elements"});
  expect_error(replaced(kBase, diag, "inertia = [[0.001, 0.0], [0.0, 0.001], [0.0, 0.0]]"),
               {"bodies 'B'.inertia[0]: expected a row of 3 numbers"});
  expect_error(replaced(kBase, diag, "inertia = 0.001"),
               {"bodies 'B'.inertia: expected 3 numbers"});
  expect_error(replaced(kBase, "inertia_per_kg = [0.01, 0.01, 0.02]",
                        "inertia_per_kg = [0.01, -0.01, 0.02]"),
               {"payload.inertia_per_kg[1]: expected a number >= 0 (m^2), got -0.01"});
}

TEST(RobotFile, NamesMustResolve) {
  expect_error(replaced(kBase, "body = \"B\"\nprefix", "body = \"D\"\nprefix"),
               {"rings[1].body: unknown body 'D' (known bodies: ground, B, C)"});
  expect_error(replaced(kBase, "body = \"C\"\nposition", "body = \"c\"\nposition"),
               {"points 'Ctop'.body: unknown body 'c'"});
  expect_error(replaced(kBase, "route = [\"A3\", \"B3\"]", "route = [\"A3\", \"B7\"]"),
               {"my_robot.toml:", "cables 'three'.route[1]: unknown point 'B7'; did you mean",
                "known points: A1, A2, A3, B1, B2, B3, Ctop"});
  expect_error(replaced(kBase, "body = \"C\"\ninertia_per_kg", "body = \"E\"\ninertia_per_kg"),
               {"payload.body: unknown body 'E'"});
  expect_error(replaced(kBase, "body = \"C\"\ninertia_per_kg", "body = \"ground\"\ninertia_per_kg"),
               {"payload.body: expected a moving body"});
  expect_error(replaced(kBase, "name = \"three\"", "name = \"one\""),
               {"cables 'one'.name: cable 'one' is defined twice"});
  expect_error(replaced(kBase, "name = \"C\"", "name = \"B\""), {"body 'B' is defined twice"});
  expect_error(replaced(kBase, "name = \"Ctop\"", "name = \"A2\""),
               {"points 'A2'.name: point 'A2' is defined twice (first at line"});
  expect_error(replaced(kBase, "name = \"B\"", "name = \"ground\""),
               {"bodies 'ground'.name: expected a body name, got 'ground'"});
}

TEST(RobotFile, CableRoutes) {
  expect_error(
      replaced(kBase, "route = [\"A3\", \"B3\"]", "route = [\"A3\"]"),
      {"cables 'three'.route: expected at least two waypoints", "got an array of 1 element"});
  expect_error(replaced(kBase, "route = [\"A3\", \"B3\"]", "route = []"),
               {"cables 'three'.route: expected at least two waypoints"});
  expect_error(replaced(kBase, "route = [\"A3\", \"B3\"]", "route = [\"B3\", \"A3\"]"),
               {"cables 'three'.route[0]: expected the first waypoint on the ground (the winch), "
                "got 'B3' on body 'B'"});
  expect_error(replaced(kBase, "route = [\"A3\", \"B3\"]", "route = [\"A3\", \"B3\", \"B3\"]"),
               {"cables 'three'.route[2]: expected a point other than the previous waypoint"});
  expect_error(
      replaced(kBase, "route = [\"A3\", \"B3\"]", "route = [\"A3\", \"A1\"]"),
      {"cables 'three'.route: expected a route through at least one point on a moving body"});
}

}  // namespace
}  // namespace cablerobot
