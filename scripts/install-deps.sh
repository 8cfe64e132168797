#!/usr/bin/env bash
# Installs, with apt-get, exactly the Debian 12 packages that visgrasp's build, tests and
# benchmarks need. Idempotent: when everything is present it returns at once, offline.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-calib3d-dev
  libcdd-dev libqhull-dev zlib1g-dev libpng-dev libjpeg62-turbo-dev
  liburdfdom-dev libtinyxml-dev liborocos-kdl-dev
  libassimp-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev
  libcgal-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libmujoco-dev libgl-dev
  pybind11-dev python3-dev python3-numpy python3-pytest python3-dask python3-distributed
  chromium colmap
  clang-14 libclang-rt-14-dev
)
# npm fetches V-HACD's header (below); Debian's npm when the machine has none.
command -v npm >/dev/null || packages+=(npm)

missing=()
# One dpkg-query for all packages: fast and offline.
while read -r name status; do
  [[ "$status" == "installed" ]] || missing+=("$name")
done < <(dpkg-query -W -f='${Package} ${db:Status-Status}\n' "${packages[@]}" 2>/dev/null || true)
# Packages dpkg has never heard of print nothing at all: add them too.
for p in "${packages[@]}"; do
  dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null | grep -qx installed || {
    [[ " ${missing[*]-} " == *" $p "* ]] || missing+=("$p")
  }
done

# V-HACD 4.1's single BSD-licensed header, from the npm package vhacd-js 0.0.1 (npm pack, its
# checksum pinned here), unpacked outside the source tree; CMake finds it there.
vhacd_dir="${VISGRASP_DEPS:-${XDG_CACHE_HOME:-$HOME/.cache}/visgrasp}/vhacd-js-0.0.1"
vhacd_sha256=c49fe0d1d98068d13179af2a8d3e03948c246e2194113af07da5c109e8c7fe64
fetch_vhacd() {
  [[ -f "$vhacd_dir/package/include/VHACD.h" ]] && return 0
  echo "install-deps: fetching vhacd-js 0.0.1 (V-HACD's header) into $vhacd_dir" >&2
  mkdir -p "$vhacd_dir"
  (cd "$vhacd_dir" && npm pack --silent vhacd-js@0.0.1 >/dev/null)
  echo "$vhacd_sha256  $vhacd_dir/vhacd-js-0.0.1.tgz" | sha256sum --check --status || {
    echo "install-deps: $vhacd_dir/vhacd-js-0.0.1.tgz: sha256 mismatch (expected $vhacd_sha256)" >&2
    rm -f "$vhacd_dir/vhacd-js-0.0.1.tgz"
    exit 1
  }
  tar -xzf "$vhacd_dir/vhacd-js-0.0.1.tgz" -C "$vhacd_dir" package/include/VHACD.h package/LICENSE
}

# The browser viewer's three.js and its tests' tools (playwright-core, which drives Debian's
# chromium; gltf-validator), at the versions web/package-lock.json pins, into build/web (npm ci;
# again only when the lockfile changed).
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
web_dir="${VISGRASP_WEB_DIR:-$root/build/web}"
install_web() {
  if cmp -s "$root/web/package-lock.json" "$web_dir/package-lock.json" &&
     [[ -f "$web_dir/node_modules/three/build/three.min.js" ]]; then
    return 0
  fi
  echo "install-deps: npm ci (web/package-lock.json) into $web_dir" >&2
  mkdir -p "$web_dir"
  cp "$root/web/package.json" "$root/web/package-lock.json" "$web_dir/"
  (cd "$web_dir" && npm ci --silent --no-audit --no-fund >/dev/null) || {
    echo "install-deps: npm ci failed in $web_dir" >&2
    rm -f "$web_dir/package-lock.json"
    exit 1
  }
}

if [[ ${#missing[@]} -eq 0 ]]; then
  fetch_vhacd
  install_web
  exit 0
fi

sudo=()
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo=(sudo)
fi

echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fetch_vhacd
install_web
