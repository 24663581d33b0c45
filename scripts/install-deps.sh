#!/usr/bin/env bash
# Install the system packages grasp needs, when they are missing: Debian's
# libz3 (the command line opens libz3.so.4 at its first solver query; the
# Python extension links it, so the wheel's build needs the -dev package)
# and neovim, the real LSP client tests/lsp.rs drives. Safe to run again:
# it does nothing when everything is present.
set -euo pipefail

need=()
for pkg in libz3-dev neovim; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || need+=("$pkg")
done
if ((${#need[@]} == 0)); then
  exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "install-deps: missing ${need[*]}, and this is not a Debian-like system; install them by hand" >&2
  exit 1
fi
sudo=""
if [[ $(id -u) != 0 ]]; then
  sudo="sudo"
fi
echo "install-deps: installing ${need[*]}" >&2
$sudo apt-get update -qq
# --no-install-recommends: otherwise apt also upgrades libc and pulls in
# 32-bit libraries.
$sudo apt-get install -y -qq --no-install-recommends "${need[@]}"
