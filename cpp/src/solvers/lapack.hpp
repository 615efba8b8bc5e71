// Fortran prototypes of the few BLAS/LAPACK routines the solvers use (Debian's LAPACK and
// OpenBLAS, column-major, 32-bit integers). Character arguments are followed by their hidden
// lengths (gfortran >= 8 passes them as size_t after all other arguments).
#pragma once

#include <cstddef>

namespace cablerobot::lapack {

using Logical = int;  // Fortran LOGICAL (gfortran default kind)

extern "C" {
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t);
// Reorders a real Schur form (LAPACK canonical 2x2 blocks) so that the selected eigenvalues
// come first (JOB = 'N': no condition estimates).
void dtrsen_(const char* job, const char* compq, const Logical* select, const int* n, double* t,
             const int* ldt, double* q, const int* ldq, double* wr, double* wi, int* m, double* s,
             double* sep, double* work, const int* lwork, int* iwork, const int* liwork, int* info,
             std::size_t, std::size_t);
// Schur factorisation of a real 2x2 matrix in standard form (one rotation).
void dlanv2_(double* a, double* b, double* c, double* d, double* rt1r, double* rt1i, double* rt2r,
             double* rt2i, double* cs, double* sn);
void dgetrf_(const int* m, const int* n, double* a, const int* lda, int* ipiv, int* info);
void dgetrs_(const char* trans, const int* n, const int* nrhs, const double* a, const int* lda,
             const int* ipiv, double* b, const int* ldb, int* info, std::size_t);
// 1-norm estimate of a linear operator by reverse communication (Hager, Higham).
void dlacn2_(const int* n, double* v, double* x, int* isgn, double* est, int* kase, int* isave);
void dgecon_(const char* norm, const int* n, const double* a, const int* lda, const double* anorm,
             double* rcond, double* work, int* iwork, int* info, std::size_t);
}

}  // namespace cablerobot::lapack
