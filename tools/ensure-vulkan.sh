#!/bin/sh
# Exit 0 when wgpu finds an adapter. Otherwise, on Debian as root, offer to
# install lavapipe (mesa-vulkan-drivers); elsewhere print what to install.
# WGPU_CARS_ASSUME_YES=1 answers the question with yes (non-interactive runs
# answer yes too, since there is nobody to ask).
PY=${1:-python3}
if "$PY" -m wgpu_cars info >/dev/null 2>&1; then
    exit 0
fi
echo "No Vulkan adapter found (wgpu needs Vulkan, Metal or D3D12)."
if [ -f /etc/debian_version ] && [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    answer=y
    if [ -t 0 ] && [ -z "$WGPU_CARS_ASSUME_YES" ]; then
        printf "Install lavapipe (software Vulkan: apt-get install -y mesa-vulkan-drivers) now? [Y/n] "
        read -r answer
    fi
    case "$answer" in
        n*|N*) echo "Not installing. Run: apt-get install -y mesa-vulkan-drivers"; exit 1 ;;
    esac
    echo "Installing lavapipe: apt-get update && apt-get install -y mesa-vulkan-drivers"
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y mesa-vulkan-drivers || exit 1
    "$PY" -m wgpu_cars info >/dev/null 2>&1 && exit 0
    echo "lavapipe is installed but wgpu still finds no adapter; run '$PY -m wgpu_cars info' for details."
    exit 1
fi
cat <<'MSG'
Install a Vulkan driver, then run `wgpu-cars info`:
  Debian/Ubuntu: sudo apt-get install -y mesa-vulkan-drivers   (lavapipe, software Vulkan)
  Fedora:        sudo dnf install mesa-vulkan-drivers
  Arch:          sudo pacman -S vulkan-swrast
  macOS/Windows: a GPU driver with Metal / D3D12 or Vulkan
MSG
exit 1
