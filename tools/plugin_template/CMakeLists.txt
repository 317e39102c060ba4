# An out-of-tree smarl plugin (README.md): one algorithm, one env, an experiment file, and a small
# program that runs a trained policy through the deployment API. Build against an installed smarl:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<smarl prefix> && cmake --build build
cmake_minimum_required(VERSION 3.18)
project(smarl_plugin_template LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(smarl 0.1 REQUIRED)

# The plugin: `smarl --plugin build/libsmarl_plugin_template.so list algos`.
add_library(smarl_plugin_template MODULE pid_lagrangian.cc lidar_swap.cc register.cc)
target_link_libraries(smarl_plugin_template PRIVATE smarl::experiments)

# The deployment example: `build/run_policy RUN_FOLDER`.
add_executable(run_policy run_policy.cc)
target_link_libraries(run_policy PRIVATE smarl::experiments)
