"""Find the installed YADE (Debian package ``yade``) without starting it."""
from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

INSTALL_HINT = "install it with: sudo apt-get update && sudo apt-get install -y yade (or run `make test`)"


class YadeNotFound(Exception):
    """YADE is not installed, or not where its launcher says."""


@dataclass(frozen=True)
class YadeInstall:
    """Where YADE lives: its launcher, the interpreter it runs on and its package folder."""

    launcher: str
    interpreter: str
    package_dir: str
    version: str


@lru_cache(maxsize=1)
def find_yade() -> YadeInstall:
    """Locate YADE from its launcher script (``yade-double``, what ``yade`` links to)."""
    from_env = os.environ.get("HARNESS_YADE")
    launcher = from_env or shutil.which("yade-double") or shutil.which("yade")
    if not launcher:
        raise YadeNotFound(f"YADE not found on PATH; {INSTALL_HINT}")
    source = f"HARNESS_YADE={from_env}" if from_env else launcher
    fix = ("set HARNESS_YADE to YADE's launcher script (e.g. /usr/bin/yade-double) or unset it"
           if from_env else INSTALL_HINT)
    if not Path(launcher).is_file():
        what = "is a directory" if Path(launcher).is_dir() else "does not exist"
        raise YadeNotFound(f"{source}: {what}; {fix}")
    try:
        with open(launcher, "rb") as fh:
            text = fh.read(1_000_000).decode("utf-8", errors="replace")
    except OSError as exc:
        raise YadeNotFound(f"{source}: cannot read ({exc.strerror}); {fix}") from None
    shebang = text.splitlines()[0] if text else ""
    interp = shebang[2:].strip().split()[0] if shebang.startswith("#!") else ""
    m = re.search(r"sys\.path\.insert\(\s*\d+\s*,\s*'([^']+/py)'\s*\)", text)
    if not interp or not os.access(interp, os.X_OK) or m is None:
        raise YadeNotFound(f"{source} is not a YADE launcher this harness understands; {fix}")
    pkg = m.group(1)
    cfg = Path(pkg) / "yade" / "config.py"
    if not cfg.exists():
        raise YadeNotFound(f"YADE's Python package is missing at {pkg}; {INSTALL_HINT}")
    vm = re.search(r"^version\s*=\s*'([^']+)'", cfg.read_text(errors="replace"), re.M)
    return YadeInstall(launcher=launcher, interpreter=interp, package_dir=pkg,
                       version=vm.group(1) if vm else "unknown")
