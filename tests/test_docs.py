"""The documentation site builds with warnings as errors (a broken page link or API reference fails)."""

import html
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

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


    # the math: marked on the pages of the laws, and every formula of the site parsed by the
    # KaTeX the site ships (as the browser will render it; an error here is a console error there)
    formulas = _formulas(site)
    for page in ("controllers", "baselines"):
        assert sum(1 for p, _, _ in formulas if p == f"{page}/index.html") >= 10, page
    assert (site / "assets" / "katex" / "katex.min.js").is_file() and (site / "assets" / "katex-init.js").is_file()
    assert not _katex_errors(formulas)


def _formulas(site: Path) -> list[tuple[str, str, bool]]:
    """(page, TeX, display) of every formula pymdownx.arithmatex marked in the built site."""
    out = []
    for page in site.rglob("*.html"):
        for m in re.finditer(r'<(span|div) class="arithmatex">(.*?)</\1>', page.read_text(), re.S):
            tex = html.unescape(m.group(2)).strip()
            out.append((str(page.relative_to(site)), tex[2:-2], tex.startswith("\\[")))
    return out


def _katex_errors(formulas: list[tuple[str, str, bool]]) -> list[str]:
    node = shutil.which("node")
    if node is None:
        if os.environ.get("FOSMC_REQUIRE_EXTRAS") == "1":
            pytest.fail("the docs' math check needs node (Debian: apt install nodejs)")
        pytest.skip("node is not installed: the docs' formulas are not parsed")
    script = ("const k = require(process.argv[1]); const items = JSON.parse(require('fs').readFileSync(0, 'utf8'));"
              "const errs = []; for (const [p, t, d] of items) { try { k.renderToString(t, {displayMode: d, "
              "throwOnError: true}); } catch (e) { errs.push(p + ': ' + e.message); } } console.log(JSON.stringify(errs));")
    katex = ROOT / "docs" / "assets" / "katex" / "katex.min.js"
    out = subprocess.run([node, "-e", script, str(katex)], input=json.dumps(formulas), capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout)


def test_a_formula_katex_cannot_parse_is_found():
    assert _katex_errors([("good", r"\dot e_1 + \mu_1 e_1^{[\mu_{11}]}", False)]) == []
    assert len(_katex_errors([("bad", r"\frac{1}{", True), ("bad2", r"\notacommand{s}", False)])) == 2


def _docs_check():
    """tools/docs_check.py (not a package), whose ROLE pattern the site and the sources are held to."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_check", ROOT / "tools" / "docs_check.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ROLE = _docs_check().ROLE


def test_docstrings_use_markdown_cross_references_not_sphinx_roles():
    """The API reference renders Markdown: ``[`Name`][fosmc.module.Name]`` becomes a link, a
    Sphinx role is printed as it is."""
    found = [f"{p.relative_to(ROOT)}:{i}" for p in (ROOT / "src").rglob("*.py")
             for i, line in enumerate(p.read_text().splitlines(), 1) if ROLE.search(line)]
    assert not found, found[:10]



def test_every_figure_is_drawn_by_make_and_shown_on_a_page():
    """docs/img holds exactly what `make docs-figures` writes (so docs-figures-check covers every
    file), and each file is shown by some page."""
    root = ROOT
    make = (root / "Makefile").read_text()
    listed = re.search(r"^DOCS_IMAGES := (.*?)(?<!\\)\n", make, re.S | re.M).group(1)
    papers = re.search(r"^DOCS_PAPER_FIGS := (.*)$", make, re.M).group(1).split()
    names = {Path(w).name for w in listed.replace("\\\n", " ").split() if w.startswith("docs/img/") and "$" not in w}
    names |= {f"paper-{f}.png" for f in papers}
    on_disk = {p.name for p in (root / "docs" / "img").iterdir()}
    assert names == on_disk
    pages = "".join(p.read_text() for p in (root / "docs").glob("*.md"))
    assert {n for n in on_disk if f"(img/{n})" not in pages} == set()
    for name in on_disk:  # each is copied by the docs-figures recipe
        assert f"docs/img/{name}" in make or name.startswith("paper-")
