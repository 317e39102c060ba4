cmake_minimum_required(VERSION 3.18)
project(smarl VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BUILD_SHARED_LIBS "Build the smarl libraries as shared libraries (plugins link against them)" ON)
option(SMARL_BUILD_TESTS "Build the GoogleTest binaries" ON)
option(SMARL_USE_TCMALLOC "Link tcmalloc_minimal into every executable (see DESIGN §11)" ON)
option(SMARL_USE_CCACHE "Compile through ccache when it is installed (docs/building.md)" ON)
option(SMARL_FUZZ "Build the libFuzzer targets of tests/fuzz/ (clang; tools/fuzz.sh)" OFF)
option(SMARL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (tools/sanitize.sh)" OFF)

# ---- ccache: a second clone of the same commit, in any folder, reuses the first one's objects ----
# base_dir makes the command lines relative to the build folder (so the clone's path drops out of
# the hash); the precompiled header needs pch_defines and time_macros, and include_file_mtime /
# include_file_ctime because the .gch is always newer than the compile that starts right after it.
# inode_cache: a hit re-hashes every header it lists (LibTorch's thousands and the 650 MB .gch),
# 3.7 s per compile; with the inode cache each file is hashed once per build, and a hit takes 0.02 s.
if(SMARL_USE_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(SMARL_CCACHE_PROGRAM ccache)
  if(SMARL_CCACHE_PROGRAM)
    # The deepest folder above both the sources and the build folder (the sources when that is /).
    set(smarl_ccache_base "${CMAKE_SOURCE_DIR}")
    string(FIND "${CMAKE_BINARY_DIR}/" "${smarl_ccache_base}/" smarl_prefix_at)
    while(NOT smarl_prefix_at EQUAL 0 AND NOT smarl_ccache_base STREQUAL "/")
      get_filename_component(smarl_ccache_base "${smarl_ccache_base}" DIRECTORY)
      string(FIND "${CMAKE_BINARY_DIR}/" "${smarl_ccache_base}/" smarl_prefix_at)
    endwhile()
    if(smarl_ccache_base STREQUAL "/" OR smarl_ccache_base STREQUAL "")
      set(smarl_ccache_base "${CMAKE_SOURCE_DIR}")
    endif()
    set(CMAKE_CXX_COMPILER_LAUNCHER
        ${CMAKE_COMMAND} -E env "CCACHE_BASEDIR=${smarl_ccache_base}"
        "CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime"
        CCACHE_INODECACHE=true ${SMARL_CCACHE_PROGRAM})
    message(STATUS "smarl: compiling through ${SMARL_CCACHE_PROGRAM} (base_dir ${smarl_ccache_base})")
  endif()
endif()

# ---- sanitizers (tools/sanitize.sh): every target of ours, compiled and linked with them ----
# UBSan stops at the first finding (no recover), so a finding fails its test. vptr is left out:
# LibTorch is not built with it, and its polymorphic types would read as false downcasts.
if(SMARL_SANITIZE)
  if(SMARL_USE_TCMALLOC)
    message(FATAL_ERROR "SMARL_SANITIZE needs -DSMARL_USE_TCMALLOC=OFF (ASan replaces the allocator)")
  endif()
  set(smarl_sanitize_flags -fsanitize=address,undefined -fno-sanitize=vptr
      -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_compile_options(${smarl_sanitize_flags})
  add_link_options(${smarl_sanitize_flags})
endif()

# ---- dependencies (Debian packages by default; any LibTorch via CMAKE_PREFIX_PATH) ----
# What the public targets need is shared with the installed smarlConfig.cmake.
include(tools/cmake/smarl_dependencies.cmake)
find_package(CLI11 REQUIRED)
if(SMARL_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
# Google Benchmark runs every `smarl bench` subcommand, part of the CLI (not optional).
find_package(benchmark REQUIRED)
if(SMARL_USE_TCMALLOC)
  find_library(TCMALLOC_MINIMAL_LIB NAMES tcmalloc_minimal libtcmalloc_minimal.so.4 REQUIRED)
endif()

# ---- install layout (docs/install.md) ----
include(GNUInstallDirs)
# Installed binaries find the smarl libraries beside them (the build tree keeps CMake's rpath).
file(RELATIVE_PATH smarl_bin_to_lib "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_LIBDIR}")
set(CMAKE_INSTALL_RPATH "$ORIGIN" "$ORIGIN/${smarl_bin_to_lib}")
set(SMARL_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/smarl")

# ---- build info (git commit for --version) ----
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE SMARL_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT SMARL_GIT_COMMIT)
  set(SMARL_GIT_COMMIT "unknown")
endif()
configure_file(core/build_info.cc.in ${CMAKE_BINARY_DIR}/generated/core/build_info.cc @ONLY)

# ---- common settings of our own targets ----
# Every target shares the same compile flags and definitions so that they can reuse one precompiled
# header of <torch/torch.h>; defines that differ per target go into generated headers instead.
function(smarl_target_settings target)
  # Installed, the headers sit under include/smarl/: both <smarl/core/graph.h> and the in-tree
  # spelling "core/graph.h" (which the headers themselves use) resolve.
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/smarl>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  if(NOT target STREQUAL "smarl_pch")
    target_precompile_headers(${target} REUSE_FROM smarl_pch)
  endif()
endfunction()

function(smarl_executable target)
  smarl_target_settings(${target})
  # Compile executables like the libraries (-fPIC, not -fPIE) so they can reuse the one PCH.
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  target_compile_options(${target} PRIVATE -fPIC)
  if(SMARL_USE_TCMALLOC)
    target_link_libraries(${target} PRIVATE ${TCMALLOC_MINIMAL_LIB})
  endif()
endfunction()

add_library(smarl_pch OBJECT tools/pch.cc)
target_link_libraries(smarl_pch PUBLIC smarl::torch nlohmann_json::nlohmann_json Eigen3::Eigen)
smarl_target_settings(smarl_pch)
target_precompile_headers(smarl_pch PUBLIC tools/pch.h)

add_subdirectory(core)
add_subdirectory(models)
add_subdirectory(envs)
add_subdirectory(algos)
add_subdirectory(experiments)
add_subdirectory(tools)
include(tools/cmake/smarl_install.cmake)

if(SMARL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SMARL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SMARL_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++): libFuzzer is clang's")
  endif()
  add_subdirectory(tests/fuzz)
endif()
