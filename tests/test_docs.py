"""The documentation site builds with warnings as errors (a broken page link or API reference fails)."""

import subprocess
import sys
from pathlib import Path

from extras import require

ROOT = Path(__file__).resolve().parents[1]


def test_docs_build_strictly(tmp_path):
    require("mkdocs")
    require("mkdocstrings")
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-3000:]
    assert (tmp_path / "site" / "api" / "controllers" / "index.html").stat().st_size > 20_000
    assert "register" in (tmp_path / "site" / "api" / "controllers" / "index.html").read_text()
    # the tables written from the code: every law from its class, the X layout from its owner
    from fosmc.controllers import registry

    laws = (tmp_path / "site" / "baselines" / "index.html").read_text()
    for kind in registry.kinds():
        assert f"<code>{kind}</code>" in laws and registry.get(kind).label in laws
    layout = (tmp_path / "site" / "architecture" / "index.html").read_text()
    assert "fosmc:laws" not in laws and "fosmc:io" not in layout  # every marker replaced
    assert "<code>M0</code>" in layout and "5 n + n²" in layout

