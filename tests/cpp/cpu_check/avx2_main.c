/* The CPU check's test program (cmake/CablerobotCpuLevel.cmake, ctest cpu_check_*): its
 * main is compiled for x86-64-v3 and uses AVX2 and FMA at once; cpp/cpu_check.c, linked in
 * and compiled for the baseline, must stop the program with its message and status 2 before
 * main runs on a CPU without them (qemu's Nehalem model), and let it run on one with them. */
#include <immintrin.h>
#include <stdio.h>

int main(void) {
  volatile double in[4] = {1.0, 2.0, 3.0, 4.0};
  double out[4];
  __m256d v = _mm256_loadu_pd((const double*)in);
  v = _mm256_fmadd_pd(v, v, v); /* x^2 + x: 2, 6, 12, 20 */
  _mm256_storeu_pd(out, v);
  printf("avx2 and fma ran: %g\n", out[0] + out[1] + out[2] + out[3]);
  return 0;
}
