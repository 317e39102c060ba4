#!/usr/bin/env bash
# Installs every Debian package smarl needs that is missing, makes OpenBLAS the active BLAS, then
# configures and builds smarl (Release) into build/, through ccache (docs/building.md). Idempotent:
# quiet and fast when all is there.
#   BUILD_DIR   build folder (default: build)
#   BUILD_TYPE  CMake build type (default: Release)
#   JOBS        parallel compile jobs (default: number of cores)
#   TARGETS     space-separated build targets (default: all; tools/run.sh builds only smarl)
#   CMAKE_ARGS  extra arguments of the first configure (tools/sanitize.sh's options)
#   EXTRA_PACKAGES  Debian packages needed beyond the list below (tools/fuzz.sh: clang)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
build_type="${BUILD_TYPE:-Release}"
jobs="${JOBS:-$(nproc)}"
read -r -a targets <<<"${TARGETS:-all}"
read -r -a cmake_args <<<"${CMAKE_ARGS:-}"

packages=(
  build-essential cmake ninja-build git pkg-config ccache
  libtorch-dev libopenblas0-pthread libopenblas-pthread-dev
  libbullet-dev libeigen3-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcairo2-dev ffmpeg libgloo-dev libgoogle-perftools-dev python3-matplotlib
)
read -r -a extra_packages <<<"${EXTRA_PACKAGES:-}"
packages+=("${extra_packages[@]}")

missing=()
for p in "${packages[@]}"; do
  status="$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)"
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if ((${#missing[@]})); then
  sudo=""
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { echo "smarl setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
    sudo="sudo"
  fi
  echo "smarl setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# LibTorch falls back to the reference BLAS (about 6x slower) unless OpenBLAS is the alternative.
arch_triplet="$(gcc -dumpmachine 2>/dev/null || echo x86_64-linux-gnu)"
for lib in libblas.so.3 liblapack.so.3; do
  name="$lib-$arch_triplet"
  want="/usr/lib/$arch_triplet/openblas-pthread/$lib"
  if [[ -e "$want" ]] && [[ "$(readlink -f "/etc/alternatives/$name" 2>/dev/null)" != "$(readlink -f "$want")" ]]; then
    ${sudo:-} update-alternatives --set "$name" "$want" >/dev/null
  fi
done

mkdir -p "$build_dir"
log="$build_dir/build.log"
if [[ ! -f "$build_dir/build.ninja" ]]; then
  echo "smarl setup: configuring $build_type build in $build_dir"
  if ! cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" \
       "${cmake_args[@]}" >"$log" 2>&1; then
    cat "$log" >&2
    exit 1
  fi
fi

# ccache's counters, to report this build's hits (ccache --print-stats: "name<TAB>value" lines).
ccache_counts() {
  command -v ccache >/dev/null || return 0
  ccache --print-stats 2>/dev/null |
    awk -F'\t' '$1 ~ /^(direct|preprocessed)_cache_hit$/ { h += $2 } $1 == "cache_miss" { m += $2 }
                 END { print h + 0, m + 0 }'
}

# Show the build only when there is something to build (ninja's "no work to do" stays quiet).
# (Count with grep -c: a grep -q that stops reading would fail the pipeline under pipefail.)
pending="$(ninja -C "$build_dir" -n "${targets[@]}" 2>/dev/null | grep -c '^\[' || true)"
if [[ "$pending" != "0" ]]; then
  echo "smarl setup: building ${targets[*]} (log: $log)"
  start=$(date +%s)
  read -r hits_before misses_before <<<"$(ccache_counts)"
  if ! cmake --build "$build_dir" -j "$jobs" --target "${targets[@]}" >"$log" 2>&1; then
    grep -E "error|FAILED" "$log" | head -40 >&2 || true
    tail -n 30 "$log" >&2
    echo "smarl setup: build failed (full log: $log)" >&2
    exit 1
  fi
  cache=""
  if [[ -n "${hits_before:-}" ]]; then
    read -r hits misses <<<"$(ccache_counts)"
    cache=" (ccache: $((hits - hits_before)) hits, $((misses - misses_before)) misses)"
  fi
  echo "smarl setup: built in $(( $(date +%s) - start )) s$cache"
fi
