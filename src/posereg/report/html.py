"""report.html: the report's markdown rendered by markdown-it-py (CommonMark and tables), as one
self-contained page: every figure embedded as a data URI, every ``##`` heading an anchor of the contents
line (:func:`posereg.text.slug`), every table in a box of its own that scrolls sideways where it is wider
than the text, so the page itself never is."""

from __future__ import annotations

import base64
from pathlib import Path

from markdown_it import MarkdownIt
from markdown_it.common.utils import escapeHtml

from posereg.text import slug

STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em;line-height:1.4}"
         ".table{overflow-x:auto;max-width:100%;margin:1em 0}"
         # a table as wide as its cells want (a long text cell wraps at 26em), in a box that scrolls sideways
         "table{border-collapse:collapse;font-size:90%;width:max-content}"
         "td,th{border:1px solid #bbb;padding:2px 6px;vertical-align:top;max-width:26em}"
         "th{background:#f0f0f0}figure{margin:1em 0}"
         "img{max-width:100%;height:auto}pre,code{overflow-wrap:anywhere}pre{background:#f4f4f4;padding:.5em;"
         "overflow:auto;white-space:pre}")


def _image(self, tokens, idx, options, env) -> str:
    """An image as a data URI, read from the figures folder; in a figure (a paragraph of one image) captioned."""
    token = tokens[idx]
    alt = escapeHtml(self.renderInlineAsText(token.children or [], options, env))
    data = base64.b64encode((env["fig_dir"] / Path(str(token.attrGet("src"))).name).read_bytes()).decode()
    caption = f"<figcaption>{alt}</figcaption>" if token.meta.get("figure") else ""
    return f'<img alt="{alt}" src="data:image/png;base64,{data}">{caption}'


def _table_open(self, tokens, idx, options, env) -> str:
    return '<div class="table">' + self.renderToken(tokens, idx, options, env)


def _table_close(self, tokens, idx, options, env) -> str:
    return self.renderToken(tokens, idx, options, env) + "</div>\n"


def _anchor_headings(tokens) -> None:
    """Each ``##`` heading gets the id its contents link names."""
    for i, token in enumerate(tokens[:-1]):
        if token.type == "heading_open" and token.tag == "h2":
            token.attrSet("id", slug(tokens[i + 1].content))


def _mark_figures(tokens) -> None:
    """A paragraph holding one image only becomes a <figure> with the image's text as its caption."""
    for i, token in enumerate(tokens[:-2]):
        inline = tokens[i + 1]
        if token.type == "paragraph_open" and inline.type == "inline" and inline.children \
                and len(inline.children) == 1 and inline.children[0].type == "image":
            token.tag = tokens[i + 2].tag = "figure"
            inline.children[0].meta["figure"] = True


def to_html(markdown: str, fig_dir: Path) -> str:
    """The page of ``markdown`` (raw HTML in it is escaped, not passed through), figures from ``fig_dir``."""
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    md.add_render_rule("image", _image)
    md.add_render_rule("table_open", _table_open)
    md.add_render_rule("table_close", _table_close)
    env = {"fig_dir": Path(fig_dir)}
    tokens = md.parse(markdown, env)
    _mark_figures(tokens)
    _anchor_headings(tokens)
    return ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>posereg report</title>"
            f"<style>{STYLE}</style></head><body>\n" + md.renderer.render(tokens, md.options, env) + "</body></html>\n")
