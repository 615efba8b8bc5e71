# The instruction-set level of a portable build (CABLEROBOT_NATIVE_ARCH=OFF) on x86-64:
# docs/dependencies.md, "Portable builds". Included by the top-level CMakeLists.txt after
# cpp/ (it adds to the targets cpp/CMakeLists.txt made: cablerobot_build_flags, the
# installable libraries).
#
# CABLEROBOT_X86_64_LEVEL (default x86-64-v3: AVX2, FMA, BMI1/2, F16C, LZCNT, MOVBE; every
# x86-64 CPU since Intel Haswell 2013 / AMD Excavator 2015, Zen included). The control loop's
# 24 x 24 Eigen kernels need AVX2 and FMA to run as fast as the native build; the x86-64
# baseline (SSE2) costs 1.17x on the 20 s run, v3 1.005x (benchmarks/bench_portable.py). The
# binaries refuse an older CPU with a message and exit status 2 before any code of that level
# runs (cpp/cpu_check.c: a constructor of priority 101, compiled for the baseline), never an
# illegal instruction. `-DCABLEROBOT_X86_64_LEVEL=x86-64` builds for any x86-64 CPU.
#
# Eigen's alignment is pinned to 16 bytes at the v2/v3 levels (EIGEN_MAX_ALIGN_BYTES), and the
# installed targets' usage requirements carry both the pin and -march=<level>, so a consumer of
# the installed C++ package compiles with the library's layout of Eigen members and its heap
# alignment. Other architectures (arm64: armv8-a) are not changed.
set(CABLEROBOT_X86_64_LEVEL "x86-64-v3" CACHE STRING
    "x86-64 instruction-set level of a portable build: x86-64, x86-64-v2 or x86-64-v3")
set_property(CACHE CABLEROBOT_X86_64_LEVEL PROPERTY STRINGS x86-64 x86-64-v2 x86-64-v3)
set(_levels x86-64 x86-64-v2 x86-64-v3)
if(NOT CABLEROBOT_X86_64_LEVEL IN_LIST _levels)
  message(FATAL_ERROR "CABLEROBOT_X86_64_LEVEL must be one of ${_levels}, got "
                      "'${CABLEROBOT_X86_64_LEVEL}'")
endif()

set(CABLEROBOT_CPU_LEVEL "baseline")  # what the build compiles for (printed below)
if(CABLEROBOT_NATIVE_ARCH)
  set(CABLEROBOT_CPU_LEVEL "native")
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$"
       AND NOT CABLEROBOT_X86_64_LEVEL STREQUAL "x86-64")
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=${CABLEROBOT_X86_64_LEVEL} CABLEROBOT_HAS_MARCH_LEVEL)
  if(NOT CABLEROBOT_HAS_MARCH_LEVEL)
    message(FATAL_ERROR "CABLEROBOT_X86_64_LEVEL: the compiler does not accept "
                        "-march=${CABLEROBOT_X86_64_LEVEL} (GCC >= 11, clang >= 12); configure "
                        "with -DCABLEROBOT_X86_64_LEVEL=x86-64")
  endif()
  set(CABLEROBOT_CPU_LEVEL "${CABLEROBOT_X86_64_LEVEL}")
  string(REPLACE "x86-64-v" "" _level_number "${CABLEROBOT_X86_64_LEVEL}")
  target_compile_options(cablerobot_build_flags INTERFACE -march=${CABLEROBOT_X86_64_LEVEL})
  target_compile_definitions(cablerobot_build_flags INTERFACE EIGEN_MAX_ALIGN_BYTES=16)
  # The installed targets carry the level too: Eigen's heap alignment follows the instruction
  # set (EIGEN_DEFAULT_ALIGN_BYTES is 32 with AVX whatever EIGEN_MAX_ALIGN_BYTES says), so a
  # consumer compiled for the baseline would free with free() a matrix the library allocated
  # 32-byte aligned by hand ("double free or corruption": scripts/cpp_consumer.sh found it).
  foreach(kind static shared)
    if(TARGET cablerobot_${kind})
      target_compile_definitions(cablerobot_${kind} PUBLIC EIGEN_MAX_ALIGN_BYTES=16)
      target_compile_options(cablerobot_${kind}
                             INTERFACE $<INSTALL_INTERFACE:-march=${CABLEROBOT_X86_64_LEVEL}>)
    endif()
  endforeach()

  # The check, compiled for the x86-64 baseline (no cablerobot_build_flags), linked as an
  # object into every executable and module of the tree (an interface source of the build
  # flags every target of the tree links) and into the installed shared library.
  add_library(cablerobot_cpu_check OBJECT ${PROJECT_SOURCE_DIR}/cpp/cpu_check.c)
  target_compile_options(cablerobot_cpu_check PRIVATE -march=x86-64 -mtune=generic)
  target_compile_definitions(cablerobot_cpu_check PRIVATE
    CABLEROBOT_CPU_CHECK_LEVEL=${_level_number}
    CABLEROBOT_CPU_CHECK_NAME="${CABLEROBOT_X86_64_LEVEL}")
  set_target_properties(cablerobot_cpu_check PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_sources(cablerobot_build_flags INTERFACE
    $<BUILD_INTERFACE:$<$<NOT:$<STREQUAL:$<TARGET_PROPERTY:TYPE>,STATIC_LIBRARY>>:$<TARGET_OBJECTS:cablerobot_cpu_check>>>)
  if(TARGET cablerobot_shared)
    target_sources(cablerobot_shared PRIVATE $<TARGET_OBJECTS:cablerobot_cpu_check>)
  endif()
endif()
message(STATUS "cablerobot: compiled for ${CABLEROBOT_CPU_LEVEL} (CABLEROBOT_NATIVE_ARCH="
               "${CABLEROBOT_NATIVE_ARCH}, CABLEROBOT_X86_64_LEVEL=${CABLEROBOT_X86_64_LEVEL})")

# Tests of the check (any build of the tree on x86-64, native included): a program whose main
# needs x86-64-v3, linked with the check, run under qemu's user-mode emulator with a CPU model
# without AVX2 (Nehalem: the message and status 2, main never runs: without the check it dies
# of SIGILL there) and with one that has it (max: main runs). Skipped without qemu-x86_64.
if(CABLEROBOT_BUILD_TESTS AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$"
   AND NOT CMAKE_CROSSCOMPILING)
  find_program(CABLEROBOT_QEMU_X86_64 NAMES qemu-x86_64-static qemu-x86_64)
  if(CABLEROBOT_QEMU_X86_64)
    add_library(cablerobot_cpu_check_v3 OBJECT ${PROJECT_SOURCE_DIR}/cpp/cpu_check.c)
    target_compile_options(cablerobot_cpu_check_v3 PRIVATE -march=x86-64 -mtune=generic)
    target_compile_definitions(cablerobot_cpu_check_v3 PRIVATE CABLEROBOT_CPU_CHECK_LEVEL=3
                               CABLEROBOT_CPU_CHECK_NAME="x86-64-v3")
    add_executable(test_cpu_check ${PROJECT_SOURCE_DIR}/tests/cpp/cpu_check/avx2_main.c
                   $<TARGET_OBJECTS:cablerobot_cpu_check_v3>)
    target_compile_options(test_cpu_check PRIVATE -march=x86-64-v3)
    enable_testing()
    foreach(model Nehalem max)
      add_test(NAME cpu_check_${model}
               COMMAND sh -c "\"$0\" -cpu ${model} \"$1\" 2>&1; echo \"exit status $?\""
                       ${CABLEROBOT_QEMU_X86_64} $<TARGET_FILE:test_cpu_check>)
    endforeach()
    set_tests_properties(cpu_check_Nehalem PROPERTIES
      PASS_REGULAR_EXPRESSION "needs an x86-64-v3 CPU, and this CPU lacks:[^\n]* avx2[^\n]*\ncablerobot: build it for any x86-64 CPU instead[^\n]*\nexit status 2"
      FAIL_REGULAR_EXPRESSION "ran:")
    set_tests_properties(cpu_check_max PROPERTIES
      PASS_REGULAR_EXPRESSION "avx2 and fma ran: 40\nexit status 0"
      FAIL_REGULAR_EXPRESSION "lacks")
  else()
    message(STATUS "cablerobot: no qemu-x86_64: the CPU check's tests are not built")
  endif()
endif()
