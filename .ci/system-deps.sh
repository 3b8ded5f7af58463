#!/bin/sh
# Mesa's llvmpipe through headless EGL (Debian's libegl1 and libgl1-mesa-dri), for the GL
# cross-check and the renders; headless Chromium and its driver (chromium, chromium-driver),
# for vpasm serve's browser tests. Installed when missing and we are root with apt; otherwise
# one line says what to install.
pkgs=""
for p in libegl1 libgl1-mesa-dri chromium chromium-driver; do
    if command -v dpkg-query >/dev/null 2>&1; then
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || pkgs="$pkgs $p"
    fi
done
if ! command -v dpkg-query >/dev/null 2>&1; then
    ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || \
        echo "vpasm: the GL cross-check needs libEGL and Mesa's llvmpipe (Debian: libegl1 libgl1-mesa-dri)"
    command -v chromedriver >/dev/null 2>&1 || \
        echo "vpasm: the browser tests need Chromium and chromedriver (Debian: chromium chromium-driver)"
    exit 0
fi
[ -z "$pkgs" ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "vpasm: installing$pkgs"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $pkgs >/dev/null
else
    echo "vpasm: the GL cross-check and the browser tests need:$pkgs (sudo apt-get install$pkgs)"
fi
