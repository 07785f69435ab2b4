"""mkdocs hook: tables written from the code when the site is built (``hooks:`` in mkdocs.yml).

* ``<!-- fosmc:laws -->`` becomes the table of every known control law
  (:func:`fosmc.controllers.registry.markdown_table`), so a law's docs row lives in its module;
* ``<!-- fosmc:io -->`` becomes the layout of a law step's vector X
  (:data:`fosmc.controllers.layout.IO`).
"""


def _laws() -> str:
    from fosmc.controllers.registry import markdown_table

    return markdown_table()


def _io() -> str:
    from fosmc.controllers.layout import IO

    return IO.markdown()


TABLES = {"<!-- fosmc:laws -->": _laws, "<!-- fosmc:io -->": _io}


def on_page_markdown(markdown, page, config, files):
    for marker, make in TABLES.items():
        if marker in markdown:
            markdown = markdown.replace(marker, make())
    return markdown
