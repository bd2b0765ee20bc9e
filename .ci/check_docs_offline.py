#!/usr/bin/env python3
"""Check the built HTML docs in a real headless browser with no network.

Usage::

    python .ci/check_docs_offline.py docs/_build/html

For the start page, one executed tutorial and the theory page, Chromium
opens the file:// URL with every network request refused (a dead proxy
and a host resolver that maps every name to "not found"), lets the page's
scripts run under a virtual-time budget, and dumps the resulting DOM.
The check then asserts that

* the page loaded (its title is there, not a browser error page);
* MathJax ran: there are at least as many ``mjx-container`` elements as
  the page has math nodes (``class="math..."`` spans/divs in the HTML the
  docs build wrote), at least one on the pages that must have formulas,
  and no ``mjx-merror`` (a TeX error);
* no raw TeX is left in the visible text (``$$``, ``\\(``, ``\\[``);
* no page of the site loads a script or a style sheet from the network.

Only the Python standard library and a Chromium binary are needed
(``apt-get install -y chromium`` on Debian).  Exit status 0 when every
check passes, 1 otherwise; each check prints one line.
"""

import argparse
import html
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

#: (page, needs formulas): the start page, a tutorial, the theory page.
PAGES = [("index.html", True), ("tutorials/case1.html", True),
         ("theory.html", True)]

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "chrome")

#: Virtual time granted to the page's scripts, ms (MathJax typesets the
#: theory page in well under a second of virtual time).
BUDGET_MS = 20000

#: Wall-clock limit per page, s (the browser is killed after it).
TIMEOUT_S = 120


def find_browser(explicit=None):
    if explicit:
        return explicit
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    sys.exit("no Chromium found; install it (apt-get install -y chromium) "
             "or pass --browser")


def dump_dom(browser, url, profile):
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-dev-shm-usage", "--no-first-run",
           f"--user-data-dir={profile}",
           # the network is blocked: every proxy connection is refused and
           # no host name resolves
           "--proxy-server=127.0.0.1:9",
           "--host-resolver-rules=MAP * ~NOTFOUND",
           f"--virtual-time-budget={BUDGET_MS}",
           "--dump-dom", url]
    out = subprocess.run(cmd, capture_output=True, text=True,
                         timeout=TIMEOUT_S, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{browser} exited with {out.returncode}: "
                           f"{out.stderr[-2000:]}")
    return out.stdout


def visible_text(dom):
    """Text of the DOM without scripts, styles, MathJax output and code."""
    dom = re.sub(r"(?is)<(script|style|mjx-container|pre|code|textarea)"
                 r"\b.*?</\1\s*>", " ", dom)
    dom = re.sub(r"(?s)<[^>]+>", " ", dom)
    return html.unescape(dom)


REMOTE = re.compile(
    r"""<(?:script[^>]*\bsrc|link[^>]*\bhref)\s*=\s*["'](?:https?:)?//""",
    re.I)


def check_page(browser, root, page, needs_math, profile):
    src = (root / page).read_text(encoding="utf-8")
    nmath = len(re.findall(r'class="[^"]*\bmath\b', src))
    dom = dump_dom(browser, (root / page).resolve().as_uri(), profile)
    problems = []
    title = re.search(r"(?is)<title>(.*?)</title>", src)
    if title and html.unescape(title.group(1)).strip()[:20] not in \
            html.unescape(dom):
        problems.append("the page did not load (title missing from DOM)")
    nmjx = len(re.findall(r"<mjx-container\b", dom))
    if needs_math and nmath == 0:
        problems.append("the page has no formulas, but should")
    if nmjx < nmath:
        problems.append(f"only {nmjx} of {nmath} formulas typeset "
                        "(MathJax did not load or did not finish)")
    if "<mjx-merror" in dom:
        problems.append("MathJax reports a TeX error (mjx-merror)")
    text = visible_text(dom)
    for raw in ("$$", "\\(", "\\["):
        k = text.find(raw)
        if k >= 0:
            problems.append(f"raw TeX {raw!r} left in the text: "
                            f"...{text[max(0, k - 40):k + 40]!r}...")
    status = "ok" if not problems else "FAILED"
    print(f"{status}: {page}: {nmjx} MathJax elements for {nmath} math "
          f"nodes" + "".join(f"\n    - {p}" for p in problems))
    return not problems


def check_no_remote(root):
    bad = []
    for path in sorted(root.rglob("*.html")):
        for m in REMOTE.finditer(path.read_text(encoding="utf-8")):
            bad.append(f"{path.relative_to(root)}: {m.group(0)}")
    print(("ok" if not bad else "FAILED") +
          f": no script or style sheet loaded from the network "
          f"({len(list(root.rglob('*.html')))} pages)"
          + "".join(f"\n    - {b}" for b in bad[:20]))
    return not bad


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("html_dir", nargs="?", default="docs/_build/html")
    ap.add_argument("--browser", default=None)
    args = ap.parse_args(argv)
    root = Path(args.html_dir)
    if not (root / "index.html").is_file():
        sys.exit(f"{root}/index.html not found: build the docs first")
    browser = find_browser(args.browser)
    ok = check_no_remote(root)
    with tempfile.TemporaryDirectory(prefix="ctrl_pwa_docs_") as profile:
        for page, needs_math in PAGES:
            if not (root / page).is_file():
                print(f"FAILED: {page} is missing")
                ok = False
                continue
            ok &= check_page(browser, root, page, needs_math, profile)
    print("offline docs check: " + ("passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
