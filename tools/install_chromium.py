"""Finding the Chromium that the explorer's browser tests drive (run by `make test` only:
rendering does not need it, so `make demo` never installs it).

Playwright cannot download its own browsers here, so the tests launch Debian's ``chromium``
package through ``executable_path``. Like tools/install_llvm.py for libLLVM, this installs it
with apt-get when run as root, and otherwise prints the one command that does. Standard
library only: it runs before the virtual environment exists.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

FIX = "as root: `apt-get install -y chromium` (Debian's package; Playwright drives it)"


def executable() -> str | None:
    """The Chromium binary on PATH (Debian: chromium; elsewhere often chromium-browser)."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def ensure(install: bool = True) -> int:
    if executable():
        return 0
    if install and os.geteuid() == 0 and shutil.which("apt-get"):
        print("shadelab: no chromium found; installing Debian's chromium for the browser tests",
              file=sys.stderr)
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        subprocess.run(["apt-get", "update", "-qq"], check=False, env=env)
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], check=False, env=env)
        if executable():
            return 0
    # Only the explorer's browser tests need it: say so, and let the rest of the set-up go on.
    print(f"shadelab: warning: no chromium found, the explorer's browser tests will fail; {FIX}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(ensure(install="--check" not in sys.argv))
