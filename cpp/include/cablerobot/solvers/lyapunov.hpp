// Kernel of the Bartels-Stewart method for the continuous Lyapunov equation in real Schur
// coordinates, used by the CARE Newton iteration (cablerobot/solvers/care.hpp).
#pragma once

#include <Eigen/Core>

namespace cablerobot {

/// Solves T^T Y + Y T = C in place for symmetric Y (n x n), T quasi-upper-triangular in
/// LAPACK's real Schur form (1x1 and 2x2 diagonal blocks; a 2x2 block is marked by a nonzero
/// subdiagonal entry). Only the lower triangle of C is read; on return C holds Y (both
/// triangles). Column-block forward substitution with the symmetric rank-2 trailing update
/// (about n^3 flops, half of a general Sylvester solve, plus O(n^2) for the block equations,
/// each solved through the explicit inverse of its at most 4x4 operator from Gauss-Jordan
/// elimination with partial pivoting); no allocation (for n <= 64 a transposed copy of T in a
/// 32 KiB stack buffer keeps the inner loops contiguous; larger n read the rows of T in place).
/// @return false (C then undefined) when a block equation T_kk^T Y + Y T_ll = R is singular
///         to working precision: eigenvalues with lambda_i + lambda_j ~ 0, i.e. T is not
///         Hurwitz (pivot below 100 eps max|T|).
/// @throws std::invalid_argument T or C not square or of different sizes.
bool solve_schur_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& T,
                          Eigen::Ref<Eigen::MatrixXd> C);

}  // namespace cablerobot
