"""mkdocs hook: tables written from the code when the site is built (``hooks:`` in mkdocs.yml).

* ``<!-- fosmc:laws -->`` becomes the table of every known control law
  (``fosmc.controllers.registry.markdown_table``), so a law's docs row lives in its module;
* ``<!-- fosmc:io -->`` becomes the layout of a law step's vector X
  (``fosmc.controllers.layout.IO``);
* ``<!-- fosmc:api -->`` becomes the API overview: every module the reference pages render
  (their ``::: module`` lines), with the first sentence of its docstring and a link to it.
"""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent


def _laws(config) -> str:
    from fosmc.controllers.registry import markdown_table

    return markdown_table()


def _io(config) -> str:
    from fosmc.controllers.layout import IO

    return IO.markdown()


def _summary(module: str) -> str:
    """The first sentence of a module's docstring, read from its source (nothing imported)."""
    path = ROOT / "src" / Path(*module.split("."))
    path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    text = " ".join(doc.split("\n\n")[0].split())
    first = re.split(r"(?<=[.:;])\s", text, maxsplit=1)[0].rstrip(".:;")
    return first.replace("|", "\\|")


def _api(config) -> str:
    """The overview's rows, in the order and under the titles of mkdocs.yml's "API reference" nav."""
    section = next(item["API reference"] for item in config["nav"] if isinstance(item, dict) and "API reference" in item)
    rows = ["| module | what it holds | page |", "|---|---|---|"]
    for entry in section:
        (title, path), = entry.items()
        page = ROOT / "docs" / path
        if page.name == "index.md":
            continue
        for line in page.read_text().splitlines():
            if line.startswith("::: "):
                module = line[4:].strip()
                rows.append(f"| [`{module}`][{module}] | {_summary(module)} | [{title}]({page.name}) |")
    return "\n".join(rows)


TABLES = {"<!-- fosmc:laws -->": _laws, "<!-- fosmc:io -->": _io, "<!-- fosmc:api -->": _api}


def on_page_markdown(markdown, page, config, files):
    for marker, make in TABLES.items():
        if marker in markdown:
            markdown = markdown.replace(marker, make(config))
    return markdown
