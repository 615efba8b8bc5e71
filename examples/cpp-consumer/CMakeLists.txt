# An out-of-tree project using the installed C++ package (docs/embedded.md):
#   cmake --install build/portable --prefix /opt/cablerobot
#   cmake -S examples/cpp-consumer -B build/consumer -DCMAKE_PREFIX_PATH=/opt/cablerobot
#   cmake --build build/consumer && build/consumer/consumer
cmake_minimum_required(VERSION 3.18)
project(cablerobot_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(cablerobot 0.1 REQUIRED)

add_executable(consumer main.cpp)                 # libcablerobot.so
target_link_libraries(consumer PRIVATE cablerobot::cablerobot)
add_executable(consumer_static main.cpp)          # libcablerobot.a
target_link_libraries(consumer_static PRIVATE cablerobot::static)
