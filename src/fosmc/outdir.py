"""Output directories that are never half-written and never mixed.

``fosmc run`` (and ``fosmc tune``'s best files) are written into a fresh temporary directory
beside the target and then put in its place in one step (``renameat2(RENAME_EXCHANGE)`` on
Linux swaps the two directories atomically; elsewhere two renames, with a window of two system
calls in which the target is missing). A kill at any moment leaves either the earlier complete
output or the new complete one, plus at most a hidden ``.NAME.tmp-PID`` directory.

A target that already holds something other than the same run is refused unless the caller
asks to overwrite it.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from .errors import OutputError

RUN_FILES = ("result.npz", "result.json", "config.toml", "summary.json")


def check_target(path: str | os.PathLike, option: str = "--out") -> Path:
    """``path`` as a usable output directory (it need not exist yet), or an OutputError naming
    ``option``: empty, an existing file, or a place this user cannot write."""
    text = os.fspath(path)
    if not text.strip():
        raise OutputError(f"{option} = {text!r}: give a directory name (an empty path would write into the current "
                          "directory)")
    p = Path(text).expanduser()
    if p.exists() and not p.is_dir():
        raise OutputError(f"{option} = {text!r} is an existing file, not a directory")
    parent = next((a for a in [p, *p.absolute().parents] if a.exists()), None)
    if parent is None or not parent.is_dir():
        raise OutputError(f"{option} = {text!r}: cannot write there ({parent or p} is not a directory)")
    try:  # a probe, not os.access: it also catches read-only mounts and pseudo file systems
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as e:
        raise OutputError(f"{option} = {text!r}: cannot write there ({parent}: {e.strerror or e})") from None
    return p


def is_empty(path: Path) -> bool:
    return not path.exists() or not any(path.iterdir())


def same_run(path: Path, config_toml: str) -> bool:
    """True when ``path`` holds a run of exactly this config (re-running it is harmless)."""
    saved = path / "config.toml"
    return saved.is_file() and saved.read_text() == config_toml and (path / "result.json").is_file()


def foreign_files(path: Path) -> list[str]:
    """Files in ``path`` that a fosmc run does not write (``--overwrite`` never deletes those)."""
    if not path.is_dir():
        return []
    return sorted(p.name for p in path.iterdir() if not (p.name in RUN_FILES or p.suffix == ".png"))


def check_overwrite(path: Path, option: str = "--out") -> None:
    """``--overwrite`` replaces a run directory, never the working directory (or one above it)
    and never files a run did not write."""
    here = Path.cwd().resolve()
    target = path.resolve()
    if target == here or target in here.parents:
        raise OutputError(f"{option} = {os.fspath(path)!r} is the working directory or holds it; give a directory of "
                          "its own")
    foreign = foreign_files(path)
    if foreign:
        shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
        raise OutputError(f"{option} = {os.fspath(path)!r} holds files that are not a fosmc run ({shown}); "
                          "--overwrite only replaces a run's own files: choose another directory")


def refuse_existing(path: Path, option: str, what: str) -> None:
    raise OutputError(f"{option} = {os.fspath(path)!r} already holds {what}; choose another directory, or pass "
                      "--overwrite to replace it (its files are removed first)")


@contextlib.contextmanager
def staged(target: Path) -> Iterator[Path]:
    """A temporary directory to write into; on a clean exit it replaces ``target`` in one step
    (on an error it is removed and ``target`` is left as it was)."""
    target = target.absolute()
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(target)
    tmp = target.parent / f".{target.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    replace_dir(tmp, target)


def remove_stale(target: Path) -> None:
    """Remove the staging directories of earlier writes to ``target`` whose process is gone
    (a run killed while it wrote)."""
    for p in target.parent.glob(f".{target.name}.*-*"):
        kind, _, pid = p.name[len(target.name) + 2:].partition("-")
        if kind in ("tmp", "old") and pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(p, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def replace_dir(new: Path, target: Path) -> None:
    """Put directory ``new`` at ``target`` (removing what was there)."""
    if not target.exists():
        os.replace(new, target)
        return
    if _exchange(new, target):
        shutil.rmtree(new)  # now the earlier directory
        return
    old = target.parent / f".{target.name}.old-{os.getpid()}"
    os.replace(target, old)
    os.replace(new, target)
    shutil.rmtree(old)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two directories atomically (Linux renameat2); False where that is not available."""
    if not hasattr(os, "uname") or os.uname().sysname != "Linux":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    return fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0
