"""Find headless Chromium for the viewer test, installing Debian's package the way .ci/run does.

``python tests/browser.py`` prints the browser's path (installing it first if needed); the viewer
test calls :func:`chromium` itself, so the README's test command works on a fresh machine too.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def find() -> str | None:
    env = os.environ.get("ROTFLOW_CHROMIUM")
    if env and os.path.exists(env):
        return env
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


def chromium() -> str:
    """The path of a Chromium binary; installs Debian's ``chromium`` package when missing and root."""
    path = find()
    if path:
        return path
    if shutil.which("apt-get") and hasattr(os, "geteuid") and os.geteuid() == 0:
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        subprocess.run(["apt-get", "update", "-q"], check=True, env=env, stdout=subprocess.DEVNULL)
        subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], check=True, env=env, stdout=subprocess.DEVNULL)
        path = find()
        if path:
            return path
    raise RuntimeError(
        "the viewer test needs Chromium: install Debian's package (apt-get install chromium) or set ROTFLOW_CHROMIUM"
    )


if __name__ == "__main__":
    print(chromium())
    sys.exit(0)
