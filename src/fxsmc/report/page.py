"""One self-contained HTML page: escaping, the stylesheet, the head and the stamp.

Every value that reaches the page goes through :func:`esc` (text) or :func:`attr` (attribute);
nothing is fetched when the page opens: styles and scripts are inline, images are data URLs.
"""

from __future__ import annotations

import datetime
import html
from collections.abc import Iterable

CSS = """
:root { --fg: #1d232a; --muted: #5b6670; --line: #d5dbe0; --bad: #b3261e; --warn: #8a5a00; --ok: #1e6b34; }
* { box-sizing: border-box; }
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--fg);
       margin: 0 auto; max-width: 1180px; padding: 16px 24px 48px; }
h1 { font-size: 22px; margin: 8px 0 2px; } h2 { font-size: 17px; margin: 28px 0 8px; border-bottom: 1px solid var(--line); }
h3 { font-size: 14px; margin: 18px 0 6px; }
.stamp, .muted { color: var(--muted); font-size: 12px; }
table { border-collapse: collapse; margin: 6px 0 12px; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid var(--line); padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f3f5f7; font-weight: 600; } td.num { text-align: right; }
td.over, span.bad { color: var(--bad); font-weight: 600; } span.warn { color: var(--warn); } span.ok { color: var(--ok); }
tr.chosen td { background: #fff6d6; }
figure { margin: 10px 0 18px; } figure img { max-width: 100%; border: 1px solid var(--line); }
figcaption { color: var(--muted); font-size: 12px; }
pre { background: #f6f8fa; border: 1px solid var(--line); padding: 8px 10px; overflow-x: auto; font-size: 12px; }
ul.files { columns: 3; font-size: 13px; } .badge { padding: 1px 8px; border-radius: 9px; color: #fff; font-size: 12px; }
.badge.ok { background: var(--ok); } .badge.bad { background: var(--bad); } .badge.warn { background: var(--warn); }
nav a { margin-right: 12px; }
"""


def esc(value) -> str:
    """Text content, escaped."""
    return html.escape(str(value), quote=False)


def attr(value) -> str:
    """An attribute value, escaped (quotes included)."""
    return html.escape(str(value), quote=True)


def stamp() -> dict:
    """The fxsmc version, the hash of its sources (the compiled cache's stamp) and the time."""
    from importlib.metadata import PackageNotFoundError, version

    from .._jit import PACKAGE_STAMP

    try:
        ver = version("fxsmc")
    except PackageNotFoundError:  # pragma: no cover - a source tree without an install
        ver = "unknown"
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    return dict(version=ver, source=PACKAGE_STAMP[:16], written=now)


def document(title: str, body: Iterable[str], head_extra: str = "") -> str:
    """The whole page: head with the inline stylesheet, the title, the stamp, then ``body``."""
    s = stamp()
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        # no request may leave the page: a Content-Security-Policy that allows inline code and data URLs only
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
        "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">",
        f"<title>{esc(title)}</title>",
        f"<style>{CSS}</style>{head_extra}</head><body>",
        f"<h1>{esc(title)}</h1>",
        f'<p class="stamp">fxsmc {esc(s["version"])} · source {esc(s["source"])} · written {esc(s["written"])}</p>',
        *body,
        "</body></html>",
    ])


def section(title: str, *parts: str, anchor: str = "") -> str:
    ident = f' id="{attr(anchor)}"' if anchor else ""
    return f"<section{ident}><h2>{esc(title)}</h2>\n" + "\n".join(p for p in parts if p) + "\n</section>"


def paragraph(text: str, cls: str = "") -> str:
    return f'<p class="{attr(cls)}">{esc(text)}</p>' if cls else f"<p>{esc(text)}</p>"


def preformatted(text: str) -> str:
    return f"<pre>{esc(text)}</pre>"


def badge(status: str) -> str:
    cls = "ok" if status == "ok" else ("warn" if status in ("not-settled",) else "bad")
    return f'<span class="badge {cls}">{esc(status)}</span>'


def links(files: Iterable[str]) -> str:
    """A list of links to the data files beside the page (relative, so the folder can move)."""
    items = "".join(f'<li><a href="{attr(f)}">{esc(f)}</a></li>' for f in files)
    return f'<ul class="files">{items}</ul>'
