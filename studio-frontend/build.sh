#!/usr/bin/env bash
# Rebuilds cosim studio's front-end into cosim/studio/static/ (committed, so installs need no npm).
# Needs node and npm; `npm ci` installs exactly what package-lock.json pins.
set -euo pipefail
cd "$(dirname "$0")"
npm ci --no-audit --no-fund
npm run build
