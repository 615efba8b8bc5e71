// Controller weights and gains as a user gives them (a scenario file's [controller] table,
// Python's SDRE(Q=...) and ComputedTorque(kp=...)) expanded to what the controllers take: the
// one definition of that rule (docs/architecture.md, "One definition of each concept").
#pragma once

#include <Eigen/Core>
#include <string>

namespace cablerobot {

/// A weight matrix (size x size) from what was given, by its number of dimensions:
///   0  a number w (given 1 x 1): w I
///   1  a diagonal d (given size x 1): diag(d)
///   2  a matrix (given size x size): itself
/// @throws std::invalid_argument "<field>: expected a number, <size> numbers (the diagonal) or
///         a <size> x <size> matrix, got <what came>" for any other shape or dimension.
Eigen::MatrixXd expand_weight(const Eigen::Ref<const Eigen::MatrixXd>& given, int dimensions,
                              int size, const std::string& field);

/// Gains (size) from what was given: a number (0 dimensions, 1 x 1) for every entry, or one
/// per entry (1 dimension, size x 1).
/// @throws std::invalid_argument "<field>: expected a number or <size> numbers, got ...".
Eigen::VectorXd expand_gains(const Eigen::Ref<const Eigen::MatrixXd>& given, int dimensions,
                             int size, const std::string& field);

}  // namespace cablerobot
