// A file name in GoogleTest's temporary directory that is this process's own: the test
// executables of two trees, two mutation workers or two CI clones that run at the same time
// on one machine never write or read each other's files (a fixed name in /tmp did: a
// mutation worker read another's half-written CSV as 0 rows).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

inline std::string unique_temp_path(const std::string& name) {
  return ::testing::TempDir() + "cablerobot_" + std::to_string(::getpid()) + "_" + name;
}
