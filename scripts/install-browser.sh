#!/usr/bin/env bash
# Install Debian's Chromium for the browser tests (tests/test_viewer.py), if it is missing.
#
# Idempotent: does nothing when /usr/bin/chromium is there. Needs root (or sudo) and apt-get.
# `apt-get update` may exit 100 when one archive (e.g. an unsigned security mirror) fails while
# the main archive still updates: that is tolerated, and the result is judged by whether
# chromium is installed at the end. The Python side (playwright) comes from pip; its own
# `playwright install` download is never used.
set -eu

CHROMIUM=/usr/bin/chromium

if [ -x "$CHROMIUM" ]; then
    echo "install-browser: $CHROMIUM is already installed ($("$CHROMIUM" --version 2>/dev/null || echo "version unknown"))"
    exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-browser: $CHROMIUM is missing and apt-get is not available; install Chromium by hand" >&2
    exit 1
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO="sudo"
    else
        echo "install-browser: installing chromium needs root (or sudo)" >&2
        exit 1
    fi
fi

status=0
$SUDO apt-get update || status=$?
if [ "$status" -ne 0 ]; then
    echo "install-browser: apt-get update exited $status; trying the install anyway" >&2
fi

status=0
$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium fonts-liberation || status=$?

if [ ! -x "$CHROMIUM" ]; then
    echo "install-browser: chromium did not install (apt-get install exited $status)" >&2
    exit 1
fi
echo "install-browser: installed $("$CHROMIUM" --version 2>/dev/null || echo "$CHROMIUM")"
