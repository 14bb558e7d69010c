#!/usr/bin/env bash
# Make Debian's chromium available for the live view's browser test (make test runs this).
# Installs it with apt when it is missing and this is root; otherwise writes why it cannot to
# the file named by $1, which the test reports as its skip reason. Quick when chromium is there.
set -u
reason_file=${1:?usage: ensure_chromium.sh REASON_FILE}
rm -f "$reason_file"
if command -v chromium >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "chromium is not installed and this is not root with apt-get (install Debian's chromium: apt-get install chromium)" > "$reason_file"
    exit 0
fi
echo "[env] installing Debian's chromium for the live view's browser test (apt-get)"
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -q --no-install-recommends chromium > /tmp/delta_apt_chromium.log 2>&1; then
    apt-get update -q >> /tmp/delta_apt_chromium.log 2>&1
    apt-get install -y -q --no-install-recommends chromium >> /tmp/delta_apt_chromium.log 2>&1
fi
if ! command -v chromium >/dev/null 2>&1; then
    echo "apt-get install chromium failed (log: /tmp/delta_apt_chromium.log)" > "$reason_file"
fi
exit 0
