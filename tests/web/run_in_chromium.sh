#!/usr/bin/env bash
# Runs web/tests/dashboard.mjs (the dashboard in headless Chromium against a real isac-twin
# --http with greedy agents), or the script named by a fifth argument (web/tests/NAME.mjs), on a
# DDS domain reserved the way tests/support/spawn.hpp does
# (flock on /tmp/isac-dds-domain-N.lock, N in 1..200, held by this shell and its children).
# Exit 77 (CTest SKIP_RETURN_CODE) when Chromium or node is missing, or the bundle is absent
# because node is. Arguments: SOURCE_DIR TWIN_EXE AGENT_EXE ARTIFACT_DIR [SCRIPT], SCRIPT a file
# of web/tests (dashboard.mjs when not given).
set -euo pipefail
source_dir="$1" twin_exe="$2" agent_exe="$3" artifact_dir="$4" script="${5:-dashboard.mjs}"
chromium="${ISAC_CHROMIUM:-/usr/bin/chromium}"
if [ ! -x "$chromium" ]; then
  echo "SKIP: $chromium is missing (scripts/setup installs Debian's chromium)"
  exit 77
fi
if ! command -v node > /dev/null; then
  echo "SKIP: node is missing (scripts/setup installs Debian's nodejs and npm)"
  exit 77
fi
if [ ! -d "$source_dir/web/node_modules/playwright-core" ] || [ ! -f "$source_dir/web/dist/index.html" ]; then
  echo "web/node_modules or web/dist is missing: build with scripts/build (it runs npm ci and the bundle step)" >&2
  exit 1
fi
for attempt in $(seq 1 400); do
  domain=$(( (RANDOM % 200) + 1 ))
  exec 9> "/tmp/isac-dds-domain-$domain.lock"
  if flock -n 9; then
    export ISAC_DDS_DOMAIN="$domain"
    break
  fi
  exec 9>&-
done
if [ -z "${ISAC_DDS_DOMAIN:-}" ]; then
  echo "no free DDS domain id in [1, 200]: every one is locked (/tmp/isac-dds-domain-*.lock)" >&2
  exit 1
fi
mkdir -p "$artifact_dir"
export ISAC_SOURCE_DIR="$source_dir" ISAC_TWIN_EXE="$twin_exe" ISAC_AGENT_EXE="$agent_exe"
export ISAC_ARTIFACT_DIR="$artifact_dir" ISAC_CHROMIUM="$chromium"
cd "$source_dir/web"
exec node "tests/$script"
