"""Fail when a table or code block of the built site is wider than the page.

Serves the built site on localhost, opens every page in headless Chromium (driven over
the DevTools protocol on a pipe, so nothing beyond the standard library is needed), and
measures each `table` and `pre` at each viewport width. An element overflows when its
content is wider than its own box (a code block that scrolls sideways) or when it sticks
out of the page's content column (a table that the theme clips behind a scroll bar).

    mkdocs build --strict && python tools/check_overflow.py site --width 1280 --width 800

Exits 1 listing page, element and overflow in px; 0 when every page fits.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import http.server
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-dev-shm-usage", "--remote-debugging-pipe",
)
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
SLACK_PX = 1  # sub-pixel rounding is not an overflow

_TRAMPOLINE = (
    "import os, sys\n"
    "r, w = int(sys.argv[1]), int(sys.argv[2])\n"
    "w = os.dup(w) if w == 3 else w\n"
    "os.dup2(r, 3)\n"
    "os.dup2(w, 4)\n"
    "[os.close(fd) for fd in {r, w} - {3, 4}]\n"
    "os.execv(sys.argv[3], sys.argv[3:])\n"
)

# Runs in the page; returns [{element, px}] for every rendered table or pre that overflows.
MEASURE = r"""
(async () => {
  if (document.fonts) { await document.fonts.ready; }
  document.querySelectorAll('details').forEach(d => { d.open = true; });
  const headings = [...document.querySelectorAll('h1, h2, h3, h4, h5, h6')];
  const clip = (text, n) => { text = text.replace(/\s+/g, ' ').trim();
                              return text.length > n ? text.slice(0, n - 1) + '…' : text; };
  const describe = (el, index) => {
    const before = headings.filter(h => h.compareDocumentPosition(el) & Node.DOCUMENT_POSITION_FOLLOWING);
    const under = before.length ? clip(before[before.length - 1].textContent.replace(/¶$/, ''), 50) : '';
    const kind = el.tagName.toLowerCase();
    const cells = [...el.querySelectorAll('tr:first-child > *')].map(c => c.textContent.trim());
    const head = kind === 'table' ? 'columns: ' + clip(cells.join(' | '), 70)
                                  : 'first line: ' + clip((el.textContent.split('\n')[0] || ''), 60);
    const prev = (el.closest('.md-typeset__scrollwrap') || el).previousElementSibling;
    const after = prev && prev.tagName === 'P' ? ` after "${clip(prev.textContent, 50)}"` : '';
    return `${kind} ${index}` + (under ? ` under "${under}"` : '') + after + ` (${head})`;
  };
  const found = [];
  const counts = {table: 0, pre: 0};
  for (const el of document.querySelectorAll('table, pre')) {
    const kind = el.tagName.toLowerCase();
    const index = ++counts[kind];
    const rect = el.getBoundingClientRect();
    if (rect.width === 0 && rect.height === 0) { continue; }  // not rendered (hidden tab)
    const column = el.closest('article') || el.parentElement;
    const style = getComputedStyle(column);
    const box = column.getBoundingClientRect();
    const left = box.left + parseFloat(style.paddingLeft);
    const right = box.right - parseFloat(style.paddingRight);
    const scrollers = kind === 'pre' ? [el, ...el.querySelectorAll(':scope > code')] : [el];
    const inner = Math.max(...scrollers.map(s => s.scrollWidth - s.clientWidth));
    const outer = Math.max(rect.right - right, left - rect.left);
    const px = Math.max(inner, outer);
    if (px > %(slack)d) { found.push({element: describe(el, index), px: Math.round(px)}); }
  }
  return found;
})()
""".replace("%(slack)d", str(SLACK_PX))


@dataclass(frozen=True)
class Overflow:
    """One element wider than its page at one viewport width."""

    page: str
    width: int
    element: str
    px: int

    def __str__(self) -> str:
        return f"{self.page} @ {self.width} px: {self.element} overflows by {self.px} px"


class BrowserError(RuntimeError):
    """Chromium could not be started, or stopped answering."""


class Browser:
    """Headless Chromium driven over the DevTools protocol on a pipe (fds 3 and 4).

    Args:
        executable: The Chromium binary.
        timeout_s: How long one command may go unanswered before the check gives up.
    """

    def __init__(self, executable: str, timeout_s: float = 60.0) -> None:
        self.timeout_s = timeout_s
        self._profile = tempfile.TemporaryDirectory(prefix="check-overflow-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # A tiny Python trampoline moves the pipe ends onto fds 3 and 4, where Chromium looks.
        command = [sys.executable, "-c", _TRAMPOLINE, str(to_browser_r), str(from_browser_w),
                   executable, *CHROMIUM_FLAGS, f"--user-data-dir={self._profile.name}", "about:blank"]
        self._process = subprocess.Popen(command, pass_fds=(to_browser_r, from_browser_w),
                                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                         stderr=subprocess.PIPE)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._events: list[dict] = []
        self._next_id = 0
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self._session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        self.call("Page.enable", session=True)

    def close(self) -> None:
        """Stop Chromium and remove its profile."""
        with contextlib.suppress(OSError):
            os.write(self._to_browser, json.dumps({"id": 0, "method": "Browser.close"}).encode() + b"\0")
        with contextlib.suppress(OSError):
            os.close(self._to_browser)
        try:
            self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        os.close(self._from_browser)
        self._process.stderr.close()
        self._profile.cleanup()

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _read(self) -> dict:
        while b"\0" not in self._buffer:
            ready, _, _ = select.select([self._from_browser], [], [], self.timeout_s)
            chunk = os.read(self._from_browser, 1 << 16) if ready else b""
            if not chunk:
                self._process.poll()
                why = "stopped answering" if ready == [] else "exited"
                raise BrowserError(f"Chromium {why} (exit status {self._process.returncode})")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, params: dict | None = None, session: bool = False) -> dict:
        """Send one protocol command and return its result, queueing events that arrive first."""
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = self._session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        while True:
            reply = self._read()
            if reply.get("id") != self._next_id:
                self._events.append(reply)
                continue
            if "error" in reply:
                raise BrowserError(f"{method} failed: {reply['error']}")
            return reply["result"]

    def _wait_for(self, event: str) -> None:
        while True:
            while self._events:
                if self._events.pop(0).get("method") == event:
                    return
            self._events.append(self._read())

    def measure(self, url: str, width: int, height: int = 900) -> list[dict]:
        """Open `url` at a `width` px viewport and return the elements that overflow."""
        self.call("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}, session=True)
        self._events.clear()
        navigated = self.call("Page.navigate", {"url": url}, session=True)
        if navigated.get("errorText"):
            raise BrowserError(f"could not open {url}: {navigated['errorText']}")
        self._wait_for("Page.loadEventFired")
        result = self.call("Runtime.evaluate", {"expression": MEASURE, "awaitPromise": True,
                                                "returnByValue": True}, session=True)
        if "exceptionDetails" in result:
            raise BrowserError(f"measuring {url} failed: {result['exceptionDetails']}")
        return result["result"]["value"]


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 - the base class's name
        pass


class _QuietServer(http.server.ThreadingHTTPServer):
    def handle_error(self, request: object, client_address: object) -> None:
        if not isinstance(sys.exc_info()[1], ConnectionError):  # the browser moved on mid-reply
            super().handle_error(request, client_address)


@contextlib.contextmanager
def serve(site: Path) -> Iterator[str]:
    """Serve `site` on a free localhost port for the duration; yields the base URL."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = _QuietServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


def site_pages(site: Path) -> list[str]:
    """The site's HTML pages as URL paths relative to its root, `index.html` dropped."""
    pages = []
    for path in sorted(site.rglob("*.html")):
        relative = path.relative_to(site).as_posix()
        pages.append(relative[: -len("index.html")] if path.name == "index.html" else relative)
    return pages


def find_chromium(given: str | None = None) -> str:
    """The Chromium binary: `given`, else the first of chromium, chromium-browser, google-chrome on PATH."""
    for name in ([given] if given else CHROMIUM_NAMES):
        found = shutil.which(name)
        if found:
            return found
    wanted = given or " or ".join(CHROMIUM_NAMES)
    raise BrowserError(f"no Chromium found (looked for {wanted}); install it, e.g. apt-get install chromium")


def check_site(site: Path, widths: tuple[int, ...] = (1280, 800), chromium: str | None = None,
               pages: list[str] | None = None) -> list[Overflow]:
    """Every table or code block of `site` that overflows at any of `widths`.

    Args:
        site: The built site's folder (holding index.html).
        widths: Viewport widths in px.
        chromium: The Chromium binary; found on PATH when None.
        pages: URL paths to check (as `site_pages` names them); all when None.
    """
    site = Path(site)
    if not (site / "index.html").is_file():
        raise FileNotFoundError(f"{site} holds no index.html: build the site first (mkdocs build)")
    known = site_pages(site)
    unknown = sorted(set(pages or ()) - set(known))
    if unknown:
        raise ValueError(f"no such page(s) in {site}: {unknown}; the site has {known}")
    overflows = []
    with serve(site) as base, Browser(find_chromium(chromium)) as browser:
        for width in widths:
            for page in pages or known:
                for hit in browser.measure(base + page, width):
                    overflows.append(Overflow(page or "/", width, hit["element"], hit["px"]))
    return overflows


def main(argv: list[str] | None = None) -> int:
    """Command line: check a built site; exit 1 listing every overflow."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("site", type=Path, nargs="?", default=Path("site"),
                        help="the built site (default: site)")
    parser.add_argument("--width", type=int, action="append", dest="widths",
                        help="viewport width in px; repeat for several (default: 1280 and 800)")
    parser.add_argument("--chromium", help="the Chromium binary (default: found on PATH)")
    parser.add_argument("--page", action="append", dest="pages",
                        help="check only this page, e.g. leaderboard/ (repeatable; default: every page)")
    args = parser.parse_args(argv)
    widths = tuple(args.widths or (1280, 800))
    if any(w < 200 for w in widths):
        parser.error(f"--width must be at least 200 px, got {widths}")
    overflows = check_site(args.site, widths, args.chromium, args.pages)
    pages = len(args.pages or site_pages(args.site))
    for overflow in overflows:
        print(overflow)
    if overflows:
        print(f"{len(overflows)} table(s) or code block(s) wider than the page "
              f"({pages} pages at {', '.join(map(str, widths))} px)")
        return 1
    print(f"no table or code block overflows ({pages} pages at {', '.join(map(str, widths))} px)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
