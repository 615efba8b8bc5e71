#include "cablerobot/control/weights.hpp"

#include <stdexcept>

namespace cablerobot {
namespace {

// What came, in the words of the messages: "3 numbers", "a 2 x 2 matrix", ...
std::string shape_of(const Eigen::Ref<const Eigen::MatrixXd>& given, int dimensions) {
  switch (dimensions) {
    case 0:
      return "a number";
    case 1:
      return std::to_string(given.size()) + " numbers";
    case 2:
      return "a " + std::to_string(given.rows()) + " x " + std::to_string(given.cols()) + " matrix";
    default:
      return "an array of " + std::to_string(dimensions) + " dimensions";
  }
}

bool is_number(const Eigen::Ref<const Eigen::MatrixXd>& given, int dimensions) {
  return dimensions == 0 && given.size() == 1;
}

bool is_vector(const Eigen::Ref<const Eigen::MatrixXd>& given, int dimensions, int size) {
  return dimensions == 1 && given.cols() == 1 && given.rows() == size;
}

}  // namespace

Eigen::MatrixXd expand_weight(const Eigen::Ref<const Eigen::MatrixXd>& given, int dimensions,
                              int size, const std::string& field) {
  if (size < 0) throw std::invalid_argument(field + ": the weight's size is negative");
  if (is_number(given, dimensions)) return given(0, 0) * Eigen::MatrixXd::Identity(size, size);
  if (is_vector(given, dimensions, size)) return given.col(0).asDiagonal();
  if (dimensions == 2 && given.rows() == size && given.cols() == size) return given;
  const std::string n = std::to_string(size);
  throw std::invalid_argument(field + ": expected a number, " + n +
                              " numbers (the diagonal) or a " + n + " x " + n + " matrix, got " +
                              shape_of(given, dimensions));
}

Eigen::VectorXd expand_gains(const Eigen::Ref<const Eigen::MatrixXd>& given, int dimensions,
                             int size, const std::string& field) {
  if (size < 0) throw std::invalid_argument(field + ": the gains' size is negative");
  if (is_number(given, dimensions)) return Eigen::VectorXd::Constant(size, given(0, 0));
  if (is_vector(given, dimensions, size)) return given.col(0);
  throw std::invalid_argument(field + ": expected a number or " + std::to_string(size) +
                              " numbers, got " + shape_of(given, dimensions));
}

}  // namespace cablerobot
