"""Keep numba's on-disk cache consistent with the kernel sources.

numba invalidates a cached function only when the file that defines it changes. Our loop
inlines kernels from other files, so editing (or upgrading) one of them could leave a cached
caller with stale machine code. At import we hash every kernel file (``_CORE_FILES`` and the
module of every built-in law, read from the registry's table); when the hash differs from the
one recorded beside the cache, the package's ``*.nbi``/``*.nbc`` files are removed and numba
recompiles. A law registered from a package of its own
([`fosmc.controllers.registry.register`][fosmc.controllers.registry.register])
inlines fosmc's blocks too: its module's cache gets a stamp of its own
([`ensure_fresh_law_cache`][fosmc._cache_guard.ensure_fresh_law_cache]), so an upgrade of fosmc drops it without
touching fosmc's. Failures (read-only installs) are ignored: numba then uses its own user-level cache location,
keyed by the installed files.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_CORE_FILES = (
    "_jit.py",
    "signed_power.py",
    "slots.py",
    "estimator.py",
    "fractional/kernels.py",
    "fractional/methods.py",
    "controllers/blocks.py",
    "controllers/layout.py",
    "controllers/fractional_smc.py",
    "controllers/implicit.py",
    "controllers/implicit_blocks.py",
    "controllers/classic.py",
    "controllers/classic_blocks.py",
    "models/base.py",
    "models/two_link.py",
    "models/tree.py",
    "models/tree_kernels.py",
    "plants/kernels.py",
    "engines/bundles.py",
    "engines/estimate.py",
    "engines/step.py",
    "engines/compiled.py",
    "realtime.py",
    "references.py",
    "disturbances.py",
)


STAMP = "numba-kernels.sha1"
_EXTRA_LAWS: list[Path] = []  # modules of laws registered from other packages


def _builtin_law_files() -> tuple[str, ...]:
    """The module of every built-in law, from the registry's one line per law (a module path
    such as ``fosmc.controllers.smc``), relative to the package."""
    from .controllers.registry import BUILTIN

    modules = dict.fromkeys(target.partition(":")[0] for target in BUILTIN.values())
    return tuple(m.removeprefix("fosmc.").replace(".", "/") + ".py" for m in modules)


def kernel_files() -> tuple[str, ...]:
    """Every fosmc file whose source ends up in compiled code, relative to the package."""
    return (*_CORE_FILES, *(f for f in _builtin_law_files() if f not in _CORE_FILES))


def law_files() -> tuple[Path, ...]:
    """The files of the built-in laws and of the laws registered from other packages."""
    root = Path(__file__).parent
    return (*(root / f for f in _builtin_law_files()), *_EXTRA_LAWS)


def kernel_digest(root: Path = Path(__file__).parent) -> str:
    digest = hashlib.sha1()
    for rel in kernel_files():
        digest.update((root / rel).read_bytes())
    return digest.hexdigest()


def _drop(folder: Path, pattern_stem: str = "*") -> bool:
    removed = False
    for pattern in (f"{pattern_stem}.nbi", f"{pattern_stem}.nbc"):
        for f in folder.rglob(pattern):
            f.unlink(missing_ok=True)
            removed = True
    return removed


def ensure_fresh_cache(root: Path = Path(__file__).parent) -> bool:
    """Drop stale numba cache files; returns True when something was removed."""
    try:
        new = kernel_digest(root)
        stamp = root / "__pycache__" / STAMP
        if stamp.is_file() and stamp.read_text() == new:
            return False
        removed = _drop(root)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(new)
        return removed
    except OSError:
        return False


def ensure_fresh_law_cache(module_file: Path) -> bool:
    """For a law module outside fosmc: drop its cached kernels when fosmc's kernel files changed
    since they were compiled (a stamp beside its cache); returns True when something was removed."""
    module_file = Path(module_file)
    if Path(__file__).parent in module_file.parents:
        return False  # a module of fosmc's own: ensure_fresh_cache covers it
    if module_file not in _EXTRA_LAWS:
        _EXTRA_LAWS.append(module_file)
    try:
        new = kernel_digest()
        cache = module_file.parent / "__pycache__"
        stamp = cache / STAMP
        if stamp.is_file() and stamp.read_text() == new:
            return False
        removed = _drop(cache, f"{module_file.stem}.*") if cache.is_dir() else False
        cache.mkdir(exist_ok=True)
        stamp.write_text(new)
        return removed
    except OSError:
        return False
