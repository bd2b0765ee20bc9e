#!/usr/bin/env python3
"""Check the built HTML docs for code that is cut off at the right.

Usage::

    python docs/_ext/check_layout.py docs/_build/html [--width 1280]

For every page of the built site (the API pages and the highlighted module
sources excluded unless ``--all``), a headless Chromium opens a copy of the
page in a window ``--width`` pixels wide (1280 by default), lets its
scripts run (MathJax changes the layout), and measures every code block:
the input cells and literal blocks (``div.highlight pre``) and the
outputs of executed cells (``div.cell_output pre``).  A block whose
``scrollWidth`` exceeds its ``clientWidth`` has text that does not fit:
cut off, or hidden behind a horizontal scroll bar.  Each such block is
printed with its page, its kind and the start of its text, and the check
fails.

One Chromium run measures every page: a temporary driver page at the top
of the site (removed afterwards) loads each page in turn into an iframe
of the given width and writes the measurements into the DOM that
``chromium --dump-dom`` prints.  Only the Python standard library and a
Chromium binary are needed (``apt-get install -y chromium`` on Debian).  The network is blocked as in
``.ci/check_docs_offline.py``.

It also checks that every section that an error message links to
(`ctrl_pwa.errors.PWAError.doc_url`) exists on ``troubleshooting.html``,
and that every executed page whose code cells draw (``plt.``,
``.plot(``, ``plot_...(``) shows at least one figure among its cell
outputs (a kernel left on a non-inline matplotlib backend outputs none).

Exit status 0 when every check passes, 1 otherwise.
"""

import argparse
import html
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "chrome")
BUDGET_MS = 5000
TIMEOUT_S = 120
MARK = "ctrl-pwa-layout-result"

#: the driver page: loads each page in turn in an iframe ``width`` pixels
#: wide, waits for its load event and MathJax, measures its code blocks and
#: finally writes every result as JSON into a <pre> that --dump-dom returns
DRIVER = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>layout check</title></head>
<body style="margin:0">
<script>
var PAGES = %(pages)s, WIDTH = %(width)d, results = {};
var SEL = {"input": "div.highlight pre", "output": "div.cell_output pre"};
function measure(doc) {
  var out = [];
  for (var kind in SEL) {
    doc.querySelectorAll(SEL[kind]).forEach(function (el) {
      if (kind === "input" && el.closest("div.cell_output")) return;
      if (el.offsetParent === null) return;            // hidden
      out.push({kind: kind, scroll: el.scrollWidth, client: el.clientWidth,
                text: (el.textContent || "").slice(0, 70)});
    });
  }
  return out;
}
function finish() {
  var res = document.createElement("pre");
  res.id = "%(mark)s";
  res.textContent = JSON.stringify(results);
  document.body.appendChild(res);
}
function next(k) {
  if (k >= PAGES.length) { finish(); return; }
  var f = document.createElement("iframe");
  f.style.width = WIDTH + "px"; f.style.height = "900px"; f.style.border = "0";
  f.onload = function () {
    var w = f.contentWindow, doc = f.contentDocument;
    var p = (w.MathJax && w.MathJax.startup && w.MathJax.startup.promise)
      ? w.MathJax.startup.promise : Promise.resolve();
    p.then(function () {
      setTimeout(function () {
        try {
          results[PAGES[k]] = {width: w.innerWidth, blocks: measure(doc)};
        } catch (e) {
          results[PAGES[k]] = {error: String(e)};
        }
        f.remove();
        next(k + 1);
      }, 300);
    });
  };
  f.src = PAGES[k];
  document.body.appendChild(f);
}
next(0);
</script>
</body></html>
"""


def find_browser(explicit=None):
    if explicit:
        return explicit
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    sys.exit("no Chromium found; install it (apt-get install -y chromium) "
             "or pass --browser")


def measure(browser, root, pages, width, profile):
    """The code blocks of every page (relative paths) as Chromium lays
    them out in a ``width``-pixel-wide frame, one browser run for all."""
    driver = root / "__layout_check__.html"
    driver.write_text(DRIVER % {"pages": json.dumps(pages), "width": width,
                                "mark": MARK}, encoding="utf-8")
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-dev-shm-usage", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           "--hide-scrollbars", "--allow-file-access-from-files",
           f"--user-data-dir={profile}",
           "--proxy-server=127.0.0.1:9",
           "--host-resolver-rules=MAP * ~NOTFOUND",
           f"--window-size={width + 20},900",
           f"--virtual-time-budget={BUDGET_MS * len(pages)}",
           "--dump-dom", driver.resolve().as_uri()]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True,
                             timeout=TIMEOUT_S + 10 * len(pages),
                             check=False)
    finally:
        driver.unlink()
    m = re.search(rf'<pre id="{MARK}">(.*?)</pre>', out.stdout, re.S)
    if not m:
        raise RuntimeError(f"no measurement (the pages did not all load "
                           f"within the time budget; browser exit "
                           f"{out.returncode}: {out.stderr[-500:]})")
    return json.loads(html.unescape(m.group(1)))


def check_anchors(root):
    """Every troubleshooting section an error message links to exists."""
    repo = Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(repo))
    from ctrl_pwa import errors

    page = root / "troubleshooting.html"
    if not page.is_file():
        print("FAILED: troubleshooting.html is missing")
        return False
    ids = set(re.findall(r'\bid="([^"]+)"', page.read_text("utf-8")))
    wanted = {}
    for obj in vars(errors).values():
        if isinstance(obj, type) and issubclass(obj, errors.PWAError):
            sec = obj.__dict__.get("doc_section")
            if isinstance(sec, str):
                wanted[sec] = obj.__name__
    # PlanningError: one subsection per reason (listed in its docstring)
    reasons = re.findall(r'``"(\w+)"``', errors.PlanningError.__doc__)
    for r in reasons:
        sec = errors.PlanningError("x", reason=r).doc_section
        wanted[sec] = f"PlanningError(reason={r!r})"
    wanted[errors.PlanningError("x").doc_section] = "PlanningError"
    missing = sorted(s for s in wanted if s not in ids)
    print(("ok" if not missing else "FAILED") +
          f": {len(wanted)} troubleshooting anchors linked by error messages"
          + "".join(f"\n    - #{s} ({wanted[s]}) is not on the page"
                    for s in missing))
    return not missing


#: a code cell that draws a figure
DRAWS = re.compile(r"```\{code-cell\}[^\n]*\n(?:(?!```).)*?"
                   r"(?:plt\.|\.plot\(|\bplot_\w+\()", re.S)


def check_figures(root, pages):
    """Every executed page whose code cells draw shows a figure."""
    src_dir = Path(__file__).resolve().parents[1]
    ok, n = True, 0
    for page in pages:
        rel = page.relative_to(root).with_suffix(".md")
        src = src_dir / rel
        if not src.is_file() or not DRAWS.search(src.read_text("utf-8")):
            continue
        n += 1
        outputs = page.read_text("utf-8").split(
            'class="cell_output docutils container"')[1:]
        figs = sum(out.split('class="cell docutils container"')[0]
                   .count("<img") for out in outputs)
        if not figs:
            print(f"FAILED: {rel.with_suffix('.html').as_posix()}: its code "
                  "cells draw, but no figure is among the cell outputs (is "
                  "the kernel's matplotlib backend inline?)")
            ok = False
    print(("ok" if ok else "FAILED") +
          f": figures shown on the {n} executed pages that draw")
    return ok


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("html_dir", nargs="?", default="docs/_build/html")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--browser", default=None)
    ap.add_argument("--all", action="store_true",
                    help="also the API pages and the module sources")
    ap.add_argument("pages", nargs="*", default=None,
                    help="pages relative to html_dir (default: every page)")
    args = ap.parse_args(argv)
    root = Path(args.html_dir)
    if not (root / "index.html").is_file():
        sys.exit(f"{root}/index.html not found: build the docs first")
    browser = find_browser(args.browser)
    if args.pages:
        pages = [root / p for p in args.pages]
    else:
        skip = {"genindex.html", "search.html", "py-modindex.html"}
        pages = [p for p in sorted(root.rglob("*.html"))
                 if p.name not in skip and not p.name.startswith("__layout")
                 and "_static" not in p.relative_to(root).parts
                 and (args.all or not set(p.relative_to(root).parts)
                      & {"api", "_modules"})]
    ok = check_anchors(root)
    ok &= check_figures(root, pages)
    bad = 0
    rels = [p.relative_to(root).as_posix() for p in pages]
    with tempfile.TemporaryDirectory(prefix="ctrl_pwa_layout_") as profile:
        results = measure(browser, root, rels, args.width, profile)
    for rel in rels:
        res = results.get(rel, {"error": "not measured"})
        if "error" in res:
            print(f"FAILED: {rel}: {res['error']}")
            bad += 1
            continue
        over = [b for b in res["blocks"] if b["scroll"] > b["client"] + 1]
        print(("ok" if not over else "FAILED") +
              f": {rel}: {len(res['blocks'])} code blocks at "
              f"{res['width']} px"
              + "".join(f"\n    - {b['kind']}: {b['scroll']} > "
                        f"{b['client']} px: {b['text']!r}" for b in over))
        bad += bool(over)
    ok &= not bad
    print(f"layout check at {args.width} px: " +
          ("passed" if ok else f"FAILED ({bad} pages with cut-off code)"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
