"""Where and when a record was made: the stamp every written record carries (date, commit, machine)."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess

from tailkit.datafiles import checkout_root


def commit() -> str:
    """The checkout's git commit (with ``+changes`` when the work tree differs from it), or ``"unknown"``
    when tailkit does not run from a git checkout (an installed wheel reports no commit of a folder round it)."""
    root = checkout_root()
    if root is None:
        return "unknown"
    git = ["git", "-C", str(root)]
    try:
        head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(
            [*git, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if head.returncode != 0:
        return "unknown"
    return head.stdout.strip() + ("+changes" if dirty.stdout.strip() else "")


def machine() -> str:
    """The machine a record was made on: architecture, cores, operating system and Python."""
    return (
        f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}"
    )


def stamp() -> dict[str, str]:
    """The stamp of a record written now: UTC date and time, commit and machine."""
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0)
    return {"date": now.isoformat(), "commit": commit(), "machine": machine()}
