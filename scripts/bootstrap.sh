#!/usr/bin/env bash
# Set up everything Venus needs on a fresh Debian machine: the Debian packages listed in
# scripts/apt-packages.txt (through apt-get when run as root) and a .venv with the pinned
# Python packages. Safe to run again: it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}

need_apt=()
while read -r pkg; do
  case "$pkg" in ''|'#'*) continue ;; esac
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || need_apt+=("$pkg")
done < scripts/apt-packages.txt

if [ ${#need_apt[@]} -gt 0 ]; then
  if [ "$(id -u)" -eq 0 ]; then
    echo "bootstrap: installing Debian packages: ${need_apt[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
  else
    echo "bootstrap: these Debian packages are missing: ${need_apt[*]}" >&2
    echo "bootstrap: run as root, or: sudo apt-get install ${need_apt[*]}" >&2
    exit 1
  fi
fi

# Every tool the build uses must really produce a binary (a package can be installed and still
# miss a runtime); checked again whenever a listed package or the check itself changes.
mkdir -p .venv
tools_key=$( { cat scripts/toolcheck.sh scripts/apt-packages.txt
               grep -vE '^(#|$)' scripts/apt-packages.txt | xargs dpkg-query -W 2>&1; } | sha1sum | cut -c1-12)
if [ ! -f ".venv/.toolcheck-$tools_key" ]; then
  bash scripts/toolcheck.sh || { echo "bootstrap: the build's tools are not all usable (see above)" >&2; exit 1; }
  rm -f .venv/.toolcheck-*
  touch ".venv/.toolcheck-$tools_key"
fi

if ! "$PY" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
  echo "bootstrap: Python 3.11 or newer is needed ($PY is $("$PY" --version 2>&1))" >&2
  exit 1
fi

stamp=.venv/.installed-$(sha1sum pyproject.toml requirements.lock | sha1sum | cut -c1-12)
if [ ! -f "$stamp" ]; then
  if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv || { echo "bootstrap: '$PY -m venv' failed: install python3-venv" >&2; exit 1; }
  fi
  echo "bootstrap: installing Python packages into .venv"
  log=$(mktemp)
  if ! { .venv/bin/python -m pip install -q --upgrade pip &&
         .venv/bin/python -m pip install -q -r requirements.lock &&
         .venv/bin/python -m pip install -q --no-deps -e . ; } >"$log" 2>&1; then
    cat "$log" >&2
    echo "bootstrap: installing the Python packages failed (see above)" >&2
    exit 1
  fi
  rm -f "$log"
  rm -f .venv/.installed-*
  touch "$stamp"
fi
