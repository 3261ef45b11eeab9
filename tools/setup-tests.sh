#!/usr/bin/env bash
# Set up everything the tests need on a fresh Debian machine (the README's test command runs
# this, then pytest):
#  - Debian's chromium and chromium-driver for the browser test of the HTML report, installed
#    with apt-get when missing (as root, or through password-less sudo);
#  - .venv with the package and every extra (engines, plotting, selenium, test tools).
set -uo pipefail
cd "$(dirname "$0")/.." || exit 1

say() { echo "setup-tests: $*" >&2; }

if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
  if [ "$(id -u)" -eq 0 ]; then
    sudo=""
  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    sudo="sudo -n"
  else
    sudo="none"
  fi
  if [ "$sudo" != none ]; then
    say "installing Debian's chromium and chromium-driver for the browser test"
    $sudo apt-get update -qq &&
      $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver ||
      { say "apt-get could not install chromium and chromium-driver"; exit 1; }
  elif [ -n "${CI:-}" ]; then
    say "the browser test needs chromium and chromium-driver, and this user cannot install them"
    say "(not root, no password-less sudo): run as root, or first: apt-get install chromium chromium-driver"
    exit 1
  else
    say "chromium and chromium-driver are missing and this user cannot install them (not root, no"
    say "password-less sudo); the browser tests will be skipped. To run them:"
    say "  sudo apt-get install chromium chromium-driver"
  fi
fi

python3 -m venv .venv && .venv/bin/pip install -e '.[all]' || { say "cannot create .venv or install the package"; exit 1; }
