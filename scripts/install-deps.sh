#!/usr/bin/env bash
# Installs the Debian 12 packages kiln needs that are not installed yet (apt-get; sudo when not root).
# Every dependency is a Debian package; nothing is downloaded from elsewhere.
set -euo pipefail

packages=(
  g++ cmake ninja-build pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers
  glslang-tools glslang-dev
  libglm-dev libopenimageio-dev libopenexr-dev libtinygltf-dev
  libcli11-dev nlohmann-json3-dev libgtest-dev libxxhash-dev
  openimageio-tools
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "kiln: installing ${missing[*]}" >&2
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "error: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo_cmd=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
