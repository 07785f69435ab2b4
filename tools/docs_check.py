"""Open every page of the built documentation site in headless Chromium, as a reader would, and
report what a reader would meet: raw Sphinx roles, math KaTeX did not render, internal links and
images that lead nowhere, tables and code blocks wider than the content column at 1280 px, and
JavaScript errors in the console.

    python tools/docs_check.py build/site          # exit status 1 when a page has a defect
    python tools/docs_check.py --self-test          # the checks on pages seeded with each defect

Chromium is Debian's (``/usr/bin/chromium``, or ``$CHROMIUM``), driven by Playwright for Python
(the docs extra installs it; no browser is downloaded). The pages are served over HTTP from the
site directory, as a web server would.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import http.server
import os
import re
import shutil
import sys
import tempfile
import threading
from pathlib import Path
from urllib.parse import unquote, urljoin, urlparse

WIDTH, HEIGHT = 1280, 900
ROLE = re.compile(r":(class|mod|func|meth|attr|data|exc|obj):`?")
# what each page is asked in the browser: the content column, the elements that may not be wider,
# the math, the links and images
PROBE = """() => {
  const column = document.querySelector('[role="main"], .md-content, main') || document.body;
  const right = column.getBoundingClientRect().right;
  const wide = [];
  for (const el of column.querySelectorAll('table, pre, .arithmatex')) {
    const box = el.getBoundingClientRect();
    const over = Math.max(el.scrollWidth - el.clientWidth, box.right - right);
    if (over > 1) wide.push(`${el.tagName.toLowerCase()} "${el.innerText.trim().slice(0, 60).replace(/\\s+/g, ' ')}" ` +
                            `${Math.round(over)} px too wide`);
  }
  const math = [...document.querySelectorAll('.arithmatex')].filter(el => !el.querySelector('.katex'))
                 .map(el => el.innerText.trim().slice(0, 60));
  const links = [...document.querySelectorAll('a[href]')].map(a => a.getAttribute('href'));
  const images = [...document.querySelectorAll('img')].map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0]);
  return {text: column.innerText, wide, math, links, images};
}"""


def chromium() -> str:
    found = os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not found:
        raise SystemExit("docs-check needs Chromium: apt-get install chromium (Debian), or set CHROMIUM to its path")
    return found


@contextlib.contextmanager
def served(site: Path):
    """The site over HTTP on a free local port (quietly)."""
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

        def handle(self):
            with contextlib.suppress(BrokenPipeError, ConnectionResetError):  # the browser dropped a request
                super().handle()

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(site)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()


def _target(site: Path, base: str, page_url: str, href: str) -> Path | None:
    """The file an internal link or image points at (None for an external one)."""
    url = urljoin(page_url, href)
    if not url.startswith(base):
        return None
    path = site / unquote(urlparse(url).path[len(urlparse(base).path):])
    return path / "index.html" if path.is_dir() or url.endswith("/") else path


def check(site: Path) -> dict[str, list[str]]:
    """Defects per page (relative path -> messages)."""
    from playwright.sync_api import sync_playwright

    site = Path(site).resolve()
    pages = sorted(p for p in site.rglob("*.html") if p.name != "404.html")
    found: dict[str, list[str]] = {}
    with served(site) as base, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium(), args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
        errors: list[str] = []
        page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(f"JavaScript error: {e}"))
        for path in pages:
            rel = str(path.relative_to(site))
            url = base + rel
            errors.clear()
            page.goto(url, wait_until="load")
            got = page.evaluate(PROBE)
            bad = list(errors)
            bad += [f"raw role {m.group(0)!r} in the text" for m in ROLE.finditer(got["text"])]
            bad += [f"unrendered math: {m}" for m in got["math"]]
            bad += got["wide"]
            for href in got["links"]:
                if href.startswith(("#", "mailto:", "javascript:")):
                    continue
                target = _target(site, base, url, href)
                if target is not None and not target.is_file():
                    bad.append(f"broken link {href}")
            for src, loaded in got["images"]:
                target = _target(site, base, url, src or "")
                if not loaded or (target is not None and not target.is_file()):
                    bad.append(f"broken image {src}")
            if bad:
                found[rel] = bad
        browser.close()
    return found


SEEDED = {
    "role.html": "<p>raising :class:`~fosmc.errors.GainError` when</p>",
    "image.html": '<p><img src="missing.png" alt="a figure"></p>',
    "link.html": '<p><a href="nowhere/">a page</a></p>',
    "wide.html": "<table><tr>" + "".join(f"<td>column_{i}_with_a_long_unbreakable_name</td>" for i in range(12)) +
                 "</tr></table>",
    "math.html": '<div class="arithmatex">\\[\\frac{1}{\\]</div>',
    "script.html": "<script>undefined_function()</script>",
}
PAGE = """<!doctype html><html><head><meta charset="utf-8">
<link rel="icon" href="data:,"><link rel="stylesheet" href="assets/katex/katex.min.css"></head>
<body><div role="main" style="width: 800px">{body}</div>
<script src="assets/katex/katex.min.js"></script><script src="assets/katex/contrib/auto-render.min.js"></script>
<script src="assets/katex-init.js"></script></body></html>"""


def self_test(assets: Path) -> int:
    """Each seeded defect found on its page, and a clean page passes."""
    with tempfile.TemporaryDirectory() as tmp:
        site = Path(tmp)
        shutil.copytree(assets, site / "assets")
        for name, body in {**SEEDED, "clean.html": '<p>fine, with math</p><div class="arithmatex">\\[e_2 = '
                                                    '\\dot e_1\\]</div>'}.items():
            (site / name).write_text(PAGE.format(body=body))
        found = check(site)
    missing = [name for name in SEEDED if name not in found]
    ok = not missing and "clean.html" not in found
    for name, bad in sorted(found.items()):
        print(f"  seeded {name}: {bad}")
    print(f"docs-check self-test: {'ok' if ok else 'FAILED'} ({len(SEEDED)} seeded defects"
          f"{', missed: ' + ', '.join(missing) if missing else ''}"
          f"{'; the clean page was flagged' if 'clean.html' in found else ''})")
    return 0 if ok else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("site", nargs="?", default="build/site")
    ap.add_argument("--self-test", action="store_true")
    args = ap.parse_args()
    root = Path(__file__).resolve().parents[1]
    if args.self_test:
        return self_test(root / "docs" / "assets")
    found = check(Path(args.site))
    for rel, bad in found.items():
        print(f"{rel}:")
        for b in bad:
            print(f"  {b}")
    pages = len(list(Path(args.site).rglob("*.html")))
    print(f"docs-check: {len(found)} of {pages} pages with defects" if found else f"docs-check: {pages} pages, no defect")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
