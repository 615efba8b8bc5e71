# Cross-compiling for 64-bit ARM (Raspberry Pi 4/5, Jetson, industrial ARM PCs) with Debian's
# cross toolchain (crossbuild-essential-arm64) against Debian's arm64 libraries (multiarch:
# /usr/lib/aarch64-linux-gnu). Tests and executables run under qemu-user (ctest uses the
# emulator below). See docs/embedded.md and scripts/arm64.sh.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# Look for libraries and packages only among the arm64 ones (programs: the host's).
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
find_program(CABLEROBOT_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64)
if(CABLEROBOT_QEMU_AARCH64)
  # -L: the arm64 loader and libc of the multiarch install (libc6:arm64).
  set(CMAKE_CROSSCOMPILING_EMULATOR ${CABLEROBOT_QEMU_AARCH64} -L /)
endif()
