// The one weight and gain expansion (control/weights.hpp) used by scenario files and Python.
#include "cablerobot/control/weights.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace cablerobot {
namespace {

using Eigen::MatrixXd;

std::string error_of(const MatrixXd& given, int dimensions, int size, bool gains = false) {
  try {
    if (gains)
      expand_gains(given, dimensions, size, "controller.kp");
    else
      expand_weight(given, dimensions, size, "controller.Q");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(Weights, ANumberDiagonalOrMatrixExpandEntryByEntry) {
  const MatrixXd number = MatrixXd::Constant(1, 1, 2.5);
  const MatrixXd w = expand_weight(number, 0, 4, "Q");
  MatrixXd diagonal(4, 1);
  diagonal << 1.0, -2.0, 3.0, 0.5;
  const MatrixXd d = expand_weight(diagonal, 1, 4, "Q");
  MatrixXd full(3, 3);
  full << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  const MatrixXd f = expand_weight(full, 2, 3, "Q");
  ASSERT_EQ(w.rows(), 4);
  ASSERT_EQ(d.rows(), 4);
  ASSERT_EQ(f.rows(), 3);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      EXPECT_EQ(w(i, j), i == j ? 2.5 : 0.0);
      EXPECT_EQ(d(i, j), i == j ? diagonal(i, 0) : 0.0);
    }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_EQ(f(i, j), 3 * i + j + 1);
  // A 1 x 1 matrix given as a matrix is a matrix, not a number: for size 3 it is refused.
  EXPECT_NE(error_of(number, 2, 3), "");
  EXPECT_EQ(expand_weight(number, 2, 1, "Q")(0, 0), 2.5);
}

TEST(Weights, GainsAreANumberForEveryEntryOrOnePerEntry) {
  const Eigen::VectorXd g = expand_gains(MatrixXd::Constant(1, 1, 7.0), 0, 3, "kp");
  ASSERT_EQ(g.size(), 3);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(g(i), 7.0);
  MatrixXd v(3, 1);
  v << 1.0, 2.0, 3.0;
  const Eigen::VectorXd h = expand_gains(v, 1, 3, "kp");
  for (int i = 0; i < 3; ++i) EXPECT_EQ(h(i), i + 1.0);
}

TEST(Weights, ErrorsNameTheFieldWhatWasExpectedAndWhatCame) {
  EXPECT_EQ(error_of(MatrixXd::Ones(3, 1), 1, 24),
            "controller.Q: expected a number, 24 numbers (the diagonal) or a 24 x 24 matrix, got "
            "3 numbers");
  EXPECT_EQ(error_of(MatrixXd::Ones(2, 2), 2, 12),
            "controller.Q: expected a number, 12 numbers (the diagonal) or a 12 x 12 matrix, got "
            "a 2 x 2 matrix");
  EXPECT_EQ(error_of(MatrixXd(), 3, 12),
            "controller.Q: expected a number, 12 numbers (the diagonal) or a 12 x 12 matrix, got "
            "an array of 3 dimensions");
  EXPECT_EQ(error_of(MatrixXd::Ones(2, 1), 1, 12, true),
            "controller.kp: expected a number or 12 numbers, got 2 numbers");
  EXPECT_EQ(error_of(MatrixXd::Ones(12, 12), 2, 12, true),
            "controller.kp: expected a number or 12 numbers, got a 12 x 12 matrix");
}

}  // namespace
}  // namespace cablerobot
