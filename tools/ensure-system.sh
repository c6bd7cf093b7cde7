#!/bin/sh
# What `make` needs from the system, offered the same way for each part:
#   vulkan  a usable wgpu adapter (Vulkan, Metal or D3D12); on Debian, lavapipe (mesa-vulkan-drivers),
#           software Vulkan, when there is none or only an OpenGL one
#   xvfb    a virtual X server for the windowed viewer tests (Debian package xvfb)
#   llvm    a libLLVM 16 or newer for the path-traced truth's LLVM variant (Debian package libllvm19; without it
#           the truth runs Mitsuba's scalar variant, about 100 times slower)
# Usage: sh tools/ensure-system.sh PYTHON PART...   Exit 0 when every part is there.
# On Debian as root it asks once before installing what is missing (apt-get); a run without a terminal
# (CI, scripts) or with WGPU_CARS_ASSUME_YES=1 answers yes. Elsewhere it prints what to install.
PY=${1:-python3}
shift
missing=""   # Debian packages to install
what=""      # their descriptions, for the question
need_vulkan=0
for part in "$@"; do
    case "$part" in
    vulkan)
        if "$PY" -m wgpu_cars info >/dev/null 2>&1; then continue; fi
        need_vulkan=1
        # the one-line reason: which adapter was found and why it cannot be used
        "$PY" -m wgpu_cars info 2>&1 >/dev/null | sed -n 's/^error: /wgpu-cars: /p'
        case "${WGPU_BACKEND_TYPE:-}" in
        "" | Vulkan | Metal | D3D12) ;;
        *) echo "WGPU_BACKEND_TYPE=$WGPU_BACKEND_TYPE forces a backend wgpu-cars cannot use; installing a driver would not help."
           exit 1 ;;
        esac
        missing="$missing mesa-vulkan-drivers"; what="$what, lavapipe (software Vulkan)" ;;
    xvfb)
        if command -v Xvfb >/dev/null 2>&1; then continue; fi
        echo "Xvfb is not installed (the windowed viewer tests run under it)."
        missing="$missing xvfb"; what="$what, Xvfb (virtual X server)" ;;
    llvm)
        if "$PY" -c "import sys; from wgpu_cars.qa.truth.backend import find_llvm, llvm_version; \
p = find_llvm(); sys.exit(0 if p and (llvm_version(p) or 99) >= 16 else 1)" >/dev/null 2>&1; then continue; fi
        echo "No libLLVM 16 or newer: the truth (wgpu-cars truth, its tests) would run Mitsuba's slow scalar variant."
        missing="$missing libllvm19"; what="$what, libLLVM 19 (Mitsuba's LLVM variant)" ;;
    *) echo "ensure-system.sh: unknown part '$part'"; exit 2 ;;
    esac
done
[ -z "$missing" ] && exit 0
what=${what#, }
if [ -f /etc/debian_version ] && [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    answer=y
    if [ -t 0 ] && [ -z "${WGPU_CARS_ASSUME_YES:-}" ]; then
        printf "Install %s now? (apt-get install -y%s) [Y/n] " "$what" "$missing"
        read -r answer
    fi
    case "$answer" in
    n* | N*) echo "Not installing. Run: apt-get install -y$missing"; exit 1 ;;
    esac
    echo "Installing $what: apt-get update && apt-get install -y --no-install-recommends$missing"
    log=$(mktemp)
    # shellcheck disable=SC2086  # word splitting of the package list is intended
    if ! (apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $missing) >"$log" 2>&1; then
        tail -n 20 "$log"; echo "apt-get failed (full log: $log)"; exit 1
    fi
    rm -f "$log"
    if [ "$need_vulkan" = 1 ] && ! "$PY" -m wgpu_cars info >/dev/null 2>&1; then
        echo "lavapipe is installed but wgpu-cars still finds no usable adapter; run '$PY -m wgpu_cars info' for details."
        exit 1
    fi
    exit 0
fi
echo "Install:$missing"
[ "$need_vulkan" = 1 ] && cat <<'MSG'
  a Vulkan driver, then run `wgpu-cars info`:
    Debian/Ubuntu: sudo apt-get install -y mesa-vulkan-drivers   (lavapipe, software Vulkan)
    Fedora:        sudo dnf install mesa-vulkan-drivers
    Arch:          sudo pacman -S vulkan-swrast
    macOS/Windows: a GPU driver with Metal / D3D12 or Vulkan
MSG
case "$missing" in *xvfb*) echo "  Xvfb: Debian/Ubuntu: sudo apt-get install -y xvfb; Fedora: sudo dnf install xorg-x11-server-Xvfb" ;; esac
exit 1
