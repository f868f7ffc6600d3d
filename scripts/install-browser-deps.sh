#!/usr/bin/env bash
# Installs what the web view's browser tests need beside the apt packages (scripts/install-deps.sh
# installs Debian's chromium): playwright-core from the npm registry, at the version
# tests/browser/package-lock.json pins. Idempotent: nothing is fetched when it is in place.
# Usage: bash scripts/install-browser-deps.sh
set -euo pipefail
cd "$(dirname "$0")/../tests/browser"
want=$(node -e 'console.log(require("./package-lock.json").packages["node_modules/playwright-core"].version)')
have=$(node -e 'try { console.log(require("./node_modules/playwright-core/package.json").version) } catch { console.log("") }')
if [[ "$have" == "$want" ]]; then
  echo "install-browser-deps: playwright-core $have present"
  exit 0
fi
# playwright-core never downloads a browser: the tests run /usr/bin/chromium.
npm ci --no-audit --no-fund --loglevel=error
