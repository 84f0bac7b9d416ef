#!/usr/bin/env bash
# Installs Debian's chromium for the browser end-to-end test, idempotently (playwright-core drives it;
# no browser is ever downloaded by a test tool: docs/toolchain.md).
set -euo pipefail
if [ -x /usr/bin/chromium ]; then exit 0; fi
if [ "$(id -u)" -ne 0 ]; then echo "[setup-browser] need root to apt-get install chromium" >&2; exit 1; fi
echo "[setup-browser] installing Debian chromium"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
/usr/bin/chromium --version
