#!/usr/bin/env bash
# Installs the Debian 12 packages kiln needs that are not installed yet (apt-get; sudo when not root).
# Every dependency is a Debian package; nothing is downloaded from elsewhere.
#   scripts/install-deps.sh          what building, testing and baking need
#   scripts/install-deps.sh --bench  also what `kiln bench` draws its Pareto plots with (matplotlib) and
#                                    what bench/instructions.sh counts with (valgrind)
#   scripts/install-deps.sh --blender  also Blender 3.4 (Debian 12's), the benchmarks' anchor, with numpy,
#                                    which its glTF importer needs (the options combine)
set -euo pipefail

packages=(
  g++ cmake ninja-build pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers
  glslang-tools glslang-dev spirv-tools
  libglm-dev libopenimageio-dev libopenexr-dev libpng-dev libtinygltf-dev
  libcli11-dev nlohmann-json3-dev libgtest-dev libxxhash-dev libtomlplusplus-dev libdeflate-dev
  openimageio-tools
)
for option in "$@"; do
  case "$option" in
    --bench) packages+=(python3 python3-matplotlib valgrind) ;;
    --blender) packages+=(blender python3-numpy) ;;
    *) echo "error: install-deps.sh: unknown option $option (--bench, --blender)" >&2; exit 2 ;;
  esac
done

# The Khronos glTF-Validator (npm) checks the meshes kiln writes; Node.js from Debian when none is here.
command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
install_validator() {
  local here
  here="$(cd "$(dirname "$0")/.." && pwd)"
  [ -d "$here/.cache/gltf-validator/node_modules/gltf-validator" ] && return 0
  echo "kiln: installing gltf-validator (npm) into .cache/gltf-validator" >&2
  npm install --silent --no-audit --no-fund --prefix "$here/.cache/gltf-validator" gltf-validator@2.0.0-dev.3.10 >&2
}

if [ ${#missing[@]} -eq 0 ]; then
  install_validator
  exit 0
fi

echo "kiln: installing ${missing[*]}" >&2
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "error: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo_cmd=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
install_validator
