#!/usr/bin/env bash
# Installs what the dashboard browser test (tests/tests/dashboard.rs) needs, and nothing it does not:
# Debian's Chromium and the pinned playwright-core driver from tests/browser/package-lock.json.
# Idempotent: each step is skipped when its result is already there.
# playwright-core never downloads a browser; the test points it at /usr/bin/chromium.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

if ! command -v chromium >/dev/null 2>&1; then
    sudo_cmd=()
    if [ "$(id -u)" -ne 0 ]; then
        sudo_cmd=(sudo)
    fi
    "${sudo_cmd[@]}" apt-get update
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y --no-install-recommends chromium fonts-dejavu-core
fi

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    echo "setup-browser.sh: node and npm are needed to drive Chromium; install them (apt-get install -y nodejs npm)" >&2
    exit 1
fi

# `npm ci` wipes node_modules, so run it only when the installed driver is not the locked one.
locked="$(node -p "require('$here/browser/package-lock.json').packages['node_modules/playwright-core'].version")"
installed="$(node -p "try { require('$here/browser/node_modules/playwright-core/package.json').version } catch (e) { '' }")"
if [ "$locked" != "$installed" ]; then
    # PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD is belt and braces: playwright-core has no install hook.
    (cd "$here/browser" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund)
fi

chromium --version
echo "playwright-core $locked"
