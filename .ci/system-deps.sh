#!/bin/sh
# Mesa's llvmpipe through headless EGL (Debian's libegl1 and libgl1-mesa-dri), for the GL
# cross-check and the renders, and libglvnd's libOpenGL (libopengl0), through which PyOpenGL
# reaches Mesa's fixed-function lighting (validate-lighting --against mesa); headless
# Chromium and its driver (chromium, chromium-driver), for vpasm serve's browser tests; a C
# compiler and CMake (gcc, cmake), which the test extra's nv2a-debug needs to build its C
# emulator of the NV2A when pip installs it. Installed when missing and we are root with apt;
# otherwise one line says what to install.
pkgs=""
for p in libegl1 libopengl0 libgl1-mesa-dri chromium chromium-driver gcc cmake; do
    if command -v dpkg-query >/dev/null 2>&1; then
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || pkgs="$pkgs $p"
    fi
done
if ! command -v dpkg-query >/dev/null 2>&1; then
    ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || \
        echo "vpasm: the GL cross-check needs libEGL and Mesa's llvmpipe (Debian: libegl1 libgl1-mesa-dri)"
    ldconfig -p 2>/dev/null | grep -q 'libOpenGL.so.0' || \
        echo "vpasm: --against mesa needs libOpenGL (Debian: libopengl0)"
    command -v chromedriver >/dev/null 2>&1 || \
        echo "vpasm: the browser tests need Chromium and chromedriver (Debian: chromium chromium-driver)"
    command -v cmake >/dev/null 2>&1 || \
        echo "vpasm: the NV2A emulator tests need a C compiler and CMake to build nv2a-debug"
    exit 0
fi
[ -z "$pkgs" ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "vpasm: installing$pkgs"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $pkgs >/dev/null
else
    echo "vpasm: the GL cross-check, the browser and emulator tests need:$pkgs (sudo apt-get install$pkgs)"
fi
