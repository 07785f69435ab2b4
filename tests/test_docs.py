"""The documentation site builds with warnings as errors (a broken page link or API reference fails)."""

import re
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
    # no Sphinx role reaches a reader (the docstrings' cross-references are links), and the API
    # overview links every module the reference renders, with its summary
    site = tmp_path / "site"
    pages = [*site.rglob("*.html"), site / "search" / "search_index.json"]
    assert not [str(p) for p in pages if ROLE.search(p.read_text())]
    overview = (site / "api" / "index.html").read_text()
    assert overview.count("autorefs-internal") >= 60
    for page in (ROOT / "docs" / "api").glob("*.md"):
        for module in re.findall(r"^::: (\S+)", page.read_text(), re.M):
            assert f'href="{page.stem}/#{module}"' in overview, module


ROLE = re.compile(r":(class|mod|func|meth|attr|data|exc|obj):`?")


def test_docstrings_use_markdown_cross_references_not_sphinx_roles():
    """The API reference renders Markdown: ``[`Name`][fosmc.module.Name]`` becomes a link, a
    Sphinx role is printed as it is."""
    found = [f"{p.relative_to(ROOT)}:{i}" for p in (ROOT / "src").rglob("*.py")
             for i, line in enumerate(p.read_text().splitlines(), 1) if ROLE.search(line)]
    assert not found, found[:10]

