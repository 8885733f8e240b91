"""report.html: the report's markdown rendered by markdown-it-py (CommonMark and tables), as one
self-contained page: every figure embedded as a data URI."""

from __future__ import annotations

import base64
from pathlib import Path

from markdown_it import MarkdownIt
from markdown_it.common.utils import escapeHtml

STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
         "table{border-collapse:collapse;margin:1em 0;font-size:90%}td,th{border:1px solid #bbb;padding:2px 6px}"
         "img{max-width:100%}pre{background:#f4f4f4;padding:.5em;overflow:auto}")


def _image(self, tokens, idx, options, env) -> str:
    """An image as a data URI, read from the figures folder; in a figure (a paragraph of one image) captioned."""
    token = tokens[idx]
    alt = escapeHtml(self.renderInlineAsText(token.children or [], options, env))
    data = base64.b64encode((env["fig_dir"] / Path(str(token.attrGet("src"))).name).read_bytes()).decode()
    caption = f"<figcaption>{alt}</figcaption>" if token.meta.get("figure") else ""
    return f'<img alt="{alt}" src="data:image/png;base64,{data}">{caption}'


def _fence(self, tokens, idx, options, env) -> str:
    """A ```mermaid block as <pre class="mermaid"> (what mermaid.js draws, where a viewer loads it)."""
    token = tokens[idx]
    if token.info.strip() == "mermaid":
        return f'<pre class="mermaid">{escapeHtml(token.content)}</pre>\n'
    return self.fence(tokens, idx, options, env)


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
    md.add_render_rule("fence", _fence)
    env = {"fig_dir": Path(fig_dir)}
    tokens = md.parse(markdown, env)
    _mark_figures(tokens)
    return ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>posereg report</title>"
            f"<style>{STYLE}</style></head><body>\n" + md.renderer.render(tokens, md.options, env) + "</body></html>\n")
