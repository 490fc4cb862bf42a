"""The headless Chromium that the viewer's tests and benchmark drive: where it is, its flags, how to install it.

One home for both tests/test_viewer.py and benchmarks/bench_viewer.py (each loads this file by
its path); scripts/install-browser.sh installs the browser named here.
"""

from __future__ import annotations

from pathlib import Path

#: Debian's chromium, as scripts/install-browser.sh installs it (playwright's own download is never used).
CHROMIUM = Path("/usr/bin/chromium")

#: What to do when the browser or playwright is missing.
INSTALL = (
    "run scripts/install-browser.sh (Debian's chromium at /usr/bin/chromium) and "
    "`pip install 'playwright>=1.40,<2'` (never `playwright install`)"
)

#: Headless, software rendering, no network of its own (no updates, sync or QUIC), no first-run pages.
ARGS = [
    "--no-sandbox",
    "--headless=new",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
