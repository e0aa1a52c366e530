#!/usr/bin/env bash
# Install qcusd and everything it needs on a fresh Debian/Ubuntu machine, into ./.venv.
#   bash install.sh          the tool
#   bash install.sh --test   the tool and its test extra (pytest, hypothesis, jinja2, playwright)
#                            and Debian's chromium for the studio's browser tests
#   (both with usd-core, the "usd" extra: see the README's "Using qcusd from a DCC" for hosts)
# System packages (apt): a libLLVM >= 17 for Dr.Jit's LLVM backend (Debian 12's default LLVM
# 15 aborts the process, see qcusd/llvm.py) and python3-venv when the interpreter lacks venv.
set -euo pipefail
cd "$(dirname "$0")"

# usd-core (pxr) is the "usd" extra: a host with its own pxr installs qcusd without it
extra="[usd]"
[ "${1:-}" = "--test" ] && extra="[usd,test]"
PYTHON="${PYTHON:-python3}"

sudo_cmd=""
if [ "$(id -u)" -ne 0 ]; then sudo_cmd="sudo"; fi
apt_updated=0
apt_install() {
  if [ "$apt_updated" -eq 0 ]; then $sudo_cmd apt-get update -qq; apt_updated=1; fi
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "$@" >/dev/null
}

have_llvm() {
  # any one of these patterns matching is enough (ls fails if any single pattern does not)
  for f in /usr/lib/*-linux-gnu/libLLVM.so.1[7-9]* /usr/lib/*-linux-gnu/libLLVM-1[7-9]*.so* \
           /usr/lib/*-linux-gnu/libLLVM.so.[2-9][0-9]* /usr/lib/llvm-1[7-9]/lib/libLLVM*.so* \
           /usr/lib/llvm-[2-9][0-9]/lib/libLLVM*.so*; do
    [ -e "$f" ] && return 0
  done
  return 1
}
if [ -z "${DRJIT_LIBLLVM_PATH:-}" ] && ! have_llvm; then
  echo "install.sh: installing libllvm19 (Dr.Jit needs LLVM >= 17)"
  apt_install libllvm19 || apt_install libllvm18 || apt_install libllvm17
fi

# The studio's browser tests drive Debian's Chromium with Playwright (its own browser download
# is not reachable here); only the test setup needs it.
if [ "${1:-}" = "--test" ] && ! command -v chromium >/dev/null 2>&1; then
  echo "install.sh: installing chromium (browser tests of qcusd studio)"
  apt_install chromium
fi

if ! "$PYTHON" -m venv --help >/dev/null 2>&1 || ! "$PYTHON" -c "import ensurepip" >/dev/null 2>&1; then
  echo "install.sh: installing python3-venv"
  apt_install python3-venv
fi

if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q ".${extra}"
echo "install.sh: qcusd installed in $(pwd)/.venv ($(.venv/bin/qcusd --version))"
