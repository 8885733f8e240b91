"""The report's page as a reader sees it: Debian's Chromium, headless, at a window size, reports what fits.

``python tests/browser.py reports/report.html`` prints the facts for any report (and writes a screenshot
beside it with ``--screenshot out.png``); the tests call :func:`page_facts`.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

# Flags for a closed network (no background connections) and root (no sandbox), as the machine notes say.
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars"]

# Run in the page once it has loaded: what the first screen holds and whether anything is wider than the window.
PROBE = """<script>
window.addEventListener('load', () => {
  const h = window.innerHeight;
  const heads = [...document.querySelectorAll('h2')];
  const conclusion = heads.find(e => e.id === 'conclusion');
  const next = conclusion ? heads[heads.indexOf(conclusion) + 1] : null;
  let end = 0;
  for (let e = conclusion && conclusion.nextElementSibling; e && e !== next; e = e.nextElementSibling) {
    end = Math.max(end, e.getBoundingClientRect().bottom);
  }
  const contents = [...document.querySelectorAll('p')].find(p => p.textContent.startsWith('Contents:'));
  const facts = {
    scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth, innerHeight: h,
    conclusionTop: conclusion ? conclusion.getBoundingClientRect().top : null, conclusionBottom: end,
    contentsBottom: contents ? contents.getBoundingClientRect().bottom : null,
    contentsLinks: contents ? [...contents.querySelectorAll('a')].map(a => a.getAttribute('href')) : [],
    anchors: heads.map(e => e.id), text: document.body.innerText,
    pageHeight: document.documentElement.scrollHeight,
  };
  const out = document.createElement('pre');
  out.id = 'probe-facts';
  out.textContent = JSON.stringify(facts);
  document.body.appendChild(out);
});
</script>"""


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def page_facts(html: Path, width: int = 1400, height: int = 900) -> dict:
    """Load ``html`` in headless Chromium at ``width`` x ``height``; what :data:`PROBE` measured."""
    exe = chromium()
    if exe is None:
        raise FileNotFoundError("chromium is not installed (make browser)")
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "page.html"
        page.write_text(Path(html).read_text().replace("</body>", PROBE + "</body>"))
        dom = subprocess.run([exe, *FLAGS, f"--user-data-dir={tmp}/profile", f"--window-size={width},{height}",
                              "--virtual-time-budget=5000", "--dump-dom", page.as_uri()],
                             capture_output=True, text=True, timeout=120).stdout
    start = dom.index('<pre id="probe-facts">') + len('<pre id="probe-facts">')
    raw = dom[start:dom.index("</pre>", start)]
    return json.loads(raw.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", '"').replace("&amp;", "&"))


def screenshot(html: Path, out: Path, width: int = 1400, height: int = 900) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([chromium(), *FLAGS, f"--user-data-dir={tmp}/profile", f"--window-size={width},{height}",
                        f"--screenshot={Path(out).resolve()}", Path(html).resolve().as_uri()],
                       capture_output=True, timeout=120, check=True)


if __name__ == "__main__":
    facts = page_facts(Path(sys.argv[1]))
    print(json.dumps({k: v for k, v in facts.items() if k != "text"}, indent=1))
    if "--screenshot" in sys.argv:
        screenshot(Path(sys.argv[1]), Path(sys.argv[sys.argv.index("--screenshot") + 1]))
