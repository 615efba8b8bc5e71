/* The CPU check of a portable x86-64 build compiled for a level above the baseline
 * (cmake/CablerobotCpuLevel.cmake, CABLEROBOT_X86_64_LEVEL; docs/dependencies.md).
 *
 * This file is compiled for the x86-64 baseline and linked into every executable and module
 * of such a build. Its constructor has priority 101, so it runs before the binary's other
 * static initialisers (those may already use AVX2): on a CPU (or an operating system) without
 * the level's instructions it names what is missing, says how to build for the baseline and
 * exits with status 2, instead of the process dying of an illegal instruction later. C, and
 * <cpuid.h> rather than __builtin_cpu_supports, so GCC and clang (the sanitizer build) agree
 * and the message lists the missing features.
 */
#if defined(__x86_64__) && defined(CABLEROBOT_CPU_CHECK_LEVEL)

#include <cpuid.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

struct cablerobot_feature {
  const char* name;
  unsigned leaf;
  char reg; /* 'b', 'c' or 'd' */
  unsigned bit;
  int level; /* the lowest x86-64 level that needs it */
};

static const struct cablerobot_feature cablerobot_features[] = {
    {"sse3", 1, 'c', 0, 2},
    {"ssse3", 1, 'c', 9, 2},
    {"cx16", 1, 'c', 13, 2},
    {"sse4.1", 1, 'c', 19, 2},
    {"sse4.2", 1, 'c', 20, 2},
    {"popcnt", 1, 'c', 23, 2},
    {"lahf_lm", 0x80000001u, 'c', 0, 2},
    {"fma", 1, 'c', 12, 3},
    {"movbe", 1, 'c', 22, 3},
    {"xsave", 1, 'c', 26, 3},
    {"avx", 1, 'c', 28, 3},
    {"f16c", 1, 'c', 29, 3},
    {"bmi1", 7, 'b', 3, 3},
    {"avx2", 7, 'b', 5, 3},
    {"bmi2", 7, 'b', 8, 3},
    {"lzcnt", 0x80000001u, 'c', 5, 3},
};

static int cablerobot_has(unsigned leaf, char reg, unsigned bit) {
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (leaf >= 0x80000000u) {
    if (__get_cpuid_max(0x80000000u, NULL) < leaf) return 0;
    __cpuid(leaf, a, b, c, d);
  } else {
    if (__get_cpuid_max(0, NULL) < leaf) return 0;
    __cpuid_count(leaf, 0, a, b, c, d);
  }
  const unsigned value = reg == 'b' ? b : reg == 'c' ? c : d;
  return (value >> bit) & 1u;
}

/* The operating system saves the AVX (YMM) registers: OSXSAVE set and XCR0 bits 1 and 2. */
static int cablerobot_os_saves_avx(void) {
  if (!cablerobot_has(1, 'c', 27)) return 0;
  unsigned lo = 0, hi = 0;
  __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  (void)hi;
  return (lo & 6u) == 6u;
}

__attribute__((constructor(101))) static void cablerobot_check_cpu(void) {
  char missing[256] = "";
  for (size_t i = 0; i < sizeof cablerobot_features / sizeof cablerobot_features[0]; ++i) {
    const struct cablerobot_feature* f = &cablerobot_features[i];
    if (f->level > CABLEROBOT_CPU_CHECK_LEVEL) continue;
    if (!cablerobot_has(f->leaf, f->reg, f->bit)) {
      strncat(missing, " ", sizeof missing - strlen(missing) - 1);
      strncat(missing, f->name, sizeof missing - strlen(missing) - 1);
    }
  }
  if (missing[0] == '\0' && CABLEROBOT_CPU_CHECK_LEVEL >= 3 && !cablerobot_os_saves_avx())
    strncat(missing, " the operating system's AVX state (XCR0)",
            sizeof missing - strlen(missing) - 1);
  if (missing[0] == '\0') return;
  fprintf(stderr,
          "cablerobot: this build needs an " CABLEROBOT_CPU_CHECK_NAME
          " CPU, and this CPU lacks:%s.\n"
          "cablerobot: build it for any x86-64 CPU instead: pip install . "
          "-Ccmake.define.CABLEROBOT_X86_64_LEVEL=x86-64 (CMake: "
          "-DCABLEROBOT_X86_64_LEVEL=x86-64); see docs/dependencies.md, \"Portable builds\".\n",
          missing);
  fflush(stderr);
  _exit(2);
}

#endif
