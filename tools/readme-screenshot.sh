#!/usr/bin/env bash
# Remake docs/report-head_first.png, the README's picture of a bundled sample's report,
# with the same headless Chromium as the browser test (tools/setup-tests.sh installs it).
set -euo pipefail
cd "$(dirname "$0")/.."
page="$(mktemp -d)/head_first.html"
.venv/bin/injury-score report samples/head_first.h5 -o "$page"
sandbox=(); [ "$(id -u)" -eq 0 ] && sandbox=(--no-sandbox)
chromium --headless "${sandbox[@]}" --disable-gpu --hide-scrollbars --force-device-scale-factor=1 \
  --window-size=900,975 --screenshot=docs/report-head_first.png "file://$page" 2>/dev/null
