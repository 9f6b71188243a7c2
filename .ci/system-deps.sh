#!/bin/sh
# System libraries the project needs beyond pip: libLLVM >= 19 for Sionna RT's CPU
# backend (Dr.Jit). Debian 12's default libLLVM 15 fails (see README, "Ray tracing").
# Installs libllvm19 with apt-get when run as root on Debian/Ubuntu; otherwise says
# what to install. Under CI=true a missing libLLVM is an error, so that the
# ray-traced tests never skip silently there.
set -eu
have_llvm() {
    for f in /usr/lib/*/libLLVM.so.1[9-9]* /usr/lib/*/libLLVM.so.[2-9][0-9]* /usr/lib/*/libLLVM-[2-9][0-9]*.so* \
             /usr/lib/*/libLLVM-19*.so* /usr/lib/llvm-*/lib/libLLVM*.so* /usr/local/lib/libLLVM*.so*; do
        case "$f" in *llvm-1[0-8]/*) continue ;; esac
        [ -e "$f" ] && return 0
    done
    return 1
}
if [ -n "${DRJIT_LIBLLVM_PATH:-}" ] || have_llvm; then
    exit 0
fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -qq libllvm19 >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq libllvm19; }
    exit 0
fi
echo "note: ray tracing (fidelity: raytrace) needs libLLVM >= 19 on a CPU: install libllvm19 (Debian/Ubuntu)," \
     "or set DRJIT_LIBLLVM_PATH; everything else works without it" >&2
if [ "${CI:-}" = true ]; then exit 1; fi
