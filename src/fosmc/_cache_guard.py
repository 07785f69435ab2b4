"""Keep numba's on-disk cache consistent with the kernel sources.

numba invalidates a cached function only when the file that defines it changes. Our loop
inlines kernels from other files, so editing (or upgrading) one of them could leave a cached
caller with stale machine code. At import we hash every kernel file; when the hash differs
from the one recorded beside the cache, the package's ``*.nbi``/``*.nbc`` files are removed
and numba recompiles. Failures (read-only installs) are ignored: numba then uses its own
user-level cache location, keyed by the installed files.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_KERNEL_FILES = (
    "_jit.py",
    "signed_power.py",
    "fractional/kernels.py",
    "fractional/methods.py",
    "controllers/blocks.py",
    "controllers/layout.py",
    "controllers/fractional_smc.py",
    "controllers/integral_surface.py",
    "controllers/aftfosmc.py",
    "controllers/implicit.py",
    "controllers/implicit_blocks.py",
    "controllers/classic.py",
    "controllers/classic_blocks.py",
    "controllers/ctc.py",
    "controllers/smc.py",
    "controllers/sta.py",
    "controllers/asmc.py",
    "controllers/asta.py",
    "controllers/ntsm.py",
    "models/base.py",
    "models/two_link.py",
    "models/tree.py",
    "models/tree_kernels.py",
    "plants/kernels.py",
    "engines/step.py",
    "engines/compiled.py",
    "realtime.py",
    "references.py",
    "disturbances.py",
)


def ensure_fresh_cache(root: Path = Path(__file__).parent) -> bool:
    """Drop stale numba cache files; returns True when something was removed."""
    try:
        digest = hashlib.sha1()
        for rel in _KERNEL_FILES:
            digest.update((root / rel).read_bytes())
        stamp = root / "__pycache__" / "numba-kernels.sha1"
        new = digest.hexdigest()
        if stamp.is_file() and stamp.read_text() == new:
            return False
        removed = False
        for pattern in ("*.nbi", "*.nbc"):
            for f in root.rglob(pattern):
                f.unlink(missing_ok=True)
                removed = True
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(new)
        return removed
    except OSError:
        return False
