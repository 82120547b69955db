"""A small report writer: headings, paragraphs, tables and PNG figures, written as
``report.md`` and a self-contained ``report.html`` (figures beside it).

Every file is written atomically. matplotlib is imported only when a figure is
added.
"""

from __future__ import annotations

import html
import io
from dataclasses import dataclass, field
from pathlib import Path

from .io import atomic_write

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 60rem; margin: 2rem auto; padding: 0 1rem;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 1rem 0; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #bbb; padding: 0.25rem 0.6rem; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #eef; }
figure { margin: 1.5rem 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9rem; color: #555; }
code { background: #f4f4f4; padding: 0 0.2rem; }
"""

# Marks every figure once loaded (data-loaded="true") or broken ("false"), so a
# headless browser can check that the report renders completely.
_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = document.querySelectorAll('img'), ok = 0;
  imgs.forEach(function (im) {
    var good = im.complete && im.naturalWidth > 0;
    im.setAttribute('data-loaded', good ? 'true' : 'false');
    if (good) { ok += 1; }
  });
  document.body.setAttribute('data-figures', ok + '/' + imgs.length);
});
"""


@dataclass
class Report:
    """Collects report blocks and writes them to a folder."""

    title: str
    out: Path
    blocks: list[tuple[str, object]] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    force: bool = False  # replace write-protected report files (see atomic_write)

    def __post_init__(self):
        self.out = Path(self.out)
        self.out.mkdir(parents=True, exist_ok=True)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("h", (level, text)))

    def paragraph(self, text: str) -> None:
        self.blocks.append(("p", text))

    def code(self, text: str) -> None:
        self.blocks.append(("code", text))

    def table(self, headers: list[str], rows: list[list], caption: str = "") -> None:
        self.blocks.append(("table", (headers, rows, caption)))

    def figure(self, fig, name: str, caption: str) -> str:
        """Save a matplotlib figure as ``name.png`` (atomically) and add it."""
        import matplotlib.pyplot as plt  # deferred: matplotlib is optional

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        fname = f"{name}.png"
        atomic_write(self.out / fname, buf.getvalue(), force=self.force)
        self.figures.append(fname)
        self.blocks.append(("fig", (fname, caption)))
        return fname

    @staticmethod
    def _cell(v) -> str:
        if isinstance(v, float):
            return f"{v:.3g}" if abs(v) < 1e-3 and v != 0 else f"{v:.2f}"
        return "" if v is None else str(v)

    def markdown(self) -> str:
        lines = [f"# {self.title}", ""]
        for kind, b in self.blocks:
            if kind == "h":
                level, text = b
                lines += ["#" * level + " " + text, ""]
            elif kind == "p":
                lines += [b, ""]
            elif kind == "code":
                lines += ["```", b, "```", ""]
            elif kind == "table":
                headers, rows, caption = b
                if caption:
                    lines += [f"*{caption}*", ""]
                lines.append("| " + " | ".join(headers) + " |")
                lines.append("|" + "|".join("---" for _ in headers) + "|")
                lines += ["| " + " | ".join(self._cell(c) for c in r) + " |" for r in rows]
                lines.append("")
            elif kind == "fig":
                fname, caption = b
                lines += [f"![{caption}]({fname})", "", f"*{caption}*", ""]
        return "\n".join(lines)

    def html(self) -> str:
        e = html.escape
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{e(self.title)}</title><style>{_CSS}</style>",
            f"<script>{_SCRIPT}</script></head><body>",
            f"<h1>{e(self.title)}</h1>",
        ]
        for kind, b in self.blocks:
            if kind == "h":
                level, text = b
                parts.append(f"<h{level}>{e(text)}</h{level}>")
            elif kind == "p":
                parts.append(f"<p>{e(b)}</p>")
            elif kind == "code":
                parts.append(f"<pre><code>{e(b)}</code></pre>")
            elif kind == "table":
                headers, rows, caption = b
                parts.append("<table>")
                if caption:
                    parts.append(f"<caption>{e(caption)}</caption>")
                parts.append("<tr>" + "".join(f"<th>{e(h)}</th>" for h in headers) + "</tr>")
                for r in rows:
                    parts.append(
                        "<tr>" + "".join(f"<td>{e(self._cell(c))}</td>" for c in r) + "</tr>"
                    )
                parts.append("</table>")
            elif kind == "fig":
                fname, caption = b
                parts.append(
                    f'<figure><img src="{e(fname)}" alt="{e(caption)}">'
                    f"<figcaption>{e(caption)}</figcaption></figure>"
                )
        parts.append("</body></html>")
        return "\n".join(parts)

    def write(self) -> Path:
        """Write report.md and report.html; returns the path of report.html."""
        atomic_write(self.out / "report.md", self.markdown(), force=self.force)
        return atomic_write(self.out / "report.html", self.html(), force=self.force)
