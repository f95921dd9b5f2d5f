"""Check a validation report folder, statically and in a headless Chromium.

``python tools/check_report.py RUN/report [--shots DIR] [--chromium PATH] [--static]``

Static (no browser): every section the report lists is present, every contents link resolves
to an id, every ``<img>`` names a PNG in the folder, no attribute or style points outside it
(``http:``, ``https:``, ``//host``, ``file:``, absolute paths).

In the browser (Chromium, network off: every host resolves to nothing and a dead proxy is set):
the report is opened from a temporary copy with a small inline script that, after the load
event, writes into the DOM which sections exist, each ``<img>``'s ``naturalWidth`` and every
resource the page fetched (``performance``); ``--dump-dom`` reads it back. Then one screenshot
per section (the other sections hidden, the window as tall as the section) goes to ``--shots``.

Prints one line per finding and a last line ``report check: OK`` or ``... N problem(s)``; exits
0 when there are none, 1 otherwise, 2 on a usage error. Standard library only.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import struct
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: window width of the screenshots [px] (the report's body is at most 1000 px wide)
WIDTH_PX = 1100
_EXTERNAL = re.compile(r"^\s*(?:[a-z][a-z0-9+.-]*:|//|/)", re.I)
_URL_IN_TEXT = re.compile(r"(?:https?:)?//[a-z0-9.-]+\.[a-z]{2,}", re.I)
_CSS_URL = re.compile(r"url\(\s*['\"]?([^'\")]+)", re.I)
_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync",
          "--hide-scrollbars", "--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND",
          "--allow-file-access-from-files"]


class _Page(HTMLParser):
    """The ids, the sections, the contents links, the images and every URL-valued attribute."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids, self.sections, self.toc, self.imgs, self.urls = set(), [], [], [], []
        self.styles, self._in_style, self._in_nav = [], False, False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "section" and "id" in a:
            self.sections.append(a["id"])
        if tag == "nav":
            self._in_nav = True
        if tag == "a" and self._in_nav and a.get("href", "").startswith("#"):
            self.toc.append(a["href"][1:])
        if tag == "img":
            self.imgs.append(a.get("src", ""))
        if tag == "style":
            self._in_style = True
        for key in ("src", "href", "srcset", "action", "data", "poster"):
            if a.get(key):
                self.urls.append((tag, key, a[key]))
        if a.get("style"):
            self.styles.append(a["style"])

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False
        if tag == "nav":
            self._in_nav = False

    def handle_data(self, data):
        if self._in_style:
            self.styles.append(data)


def png_size(path: Path) -> tuple[int, int] | None:
    """``(width, height)`` of a PNG file, or None when it is not one."""
    head = path.read_bytes()[:33]
    if len(head) < 33 or not head.startswith(PNG_SIGNATURE) or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def static_problems(report_dir: Path) -> tuple[list[str], _Page]:
    """Problems of the folder found without a browser, and the parsed page."""
    index = report_dir / "index.html"
    page = _Page()
    if not index.is_file():
        return [f"{index}: missing"], page
    text = index.read_text(encoding="utf-8")
    page.feed(text)
    out = []
    if not page.sections:
        out.append("no <section id=...> in the page")
    if not page.toc:
        out.append("no contents (<nav> with #anchor links)")
    for anchor in page.toc:
        if anchor not in page.ids:
            out.append(f"contents link #{anchor} resolves to no id")
    for sec in page.sections:
        if sec not in page.toc:
            out.append(f"section {sec!r} is not in the contents")
    for tag, key, url in page.urls:
        if key == "href" and url.startswith("#"):
            if url[1:] not in page.ids:
                out.append(f"<{tag} {key}={url!r}> resolves to no id")
        elif _EXTERNAL.match(url):
            out.append(f"<{tag} {key}={url!r}> points outside the folder")
    for css in page.styles:
        for url in _CSS_URL.findall(css):
            if _EXTERNAL.match(url):
                out.append(f"style url({url!r}) points outside the folder")
    for url in _URL_IN_TEXT.findall(text):
        out.append(f"URL {url!r} in the page")
    if not page.imgs:
        out.append("no <img> in the page")
    for src in page.imgs:
        path = report_dir / src
        if not src or not path.is_file():
            out.append(f"<img src={src!r}>: no such file in the folder")
        elif png_size(path) is None:
            out.append(f"<img src={src!r}>: not a PNG file")
    return out, page


_PROBE = """<script>
window.addEventListener('load', function () {
  var r = {sections: {}, images: [], resources: []};
  document.querySelectorAll('section[id]').forEach(function (s) {
    r.sections[s.id] = Math.ceil(s.getBoundingClientRect().height); });
  document.querySelectorAll('img').forEach(function (i) {
    r.images.push({src: i.getAttribute('src'), complete: i.complete,
                   naturalWidth: i.naturalWidth, width: i.getBoundingClientRect().width}); });
  performance.getEntriesByType('resource').forEach(function (e) { r.resources.push(e.name); });
  r.location = String(location.href);
  var pre = document.createElement('pre');
  pre.id = 'rrrvib-check';
  pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
});
</script>"""


def _chromium(chromium: str, profile: Path, *args, timeout_s: float = 120.0) -> str:
    cmd = [chromium, *_FLAGS, f"--user-data-dir={profile}", *args]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    if done.returncode != 0:
        raise RuntimeError(f"chromium exited {done.returncode}: "
                           f"{done.stderr.strip().splitlines()[-1:] or ''}")
    return done.stdout


def _with_head(text: str, extra: str) -> str:
    return text.replace("</head>", extra + "</head>", 1)


def browser_problems(report_dir: Path, page: _Page, shots: Path | None,
                     chromium: str = CHROMIUM) -> tuple[list[str], dict]:
    """Problems seen in Chromium, and the probe's record (sections, images, resources)."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        copy = tmp / "report"
        shutil.copytree(report_dir, copy)
        profile = tmp / "profile"
        profile.mkdir()
        text = (copy / "index.html").read_text(encoding="utf-8")
        probe = copy / "_check.html"
        probe.write_text(text.replace("</body>", _PROBE + "</body>", 1), encoding="utf-8")
        dom = _chromium(chromium, profile, f"--window-size={WIDTH_PX},1000",
                        "--virtual-time-budget=10000", "--dump-dom", probe.as_uri())
        m = re.search(r"<pre id=\"rrrvib-check\">(.*?)</pre>", dom, re.S)
        if m is None:
            return ["the page's check script did not run (no result in the DOM)"], {}
        import html as _html

        record = json.loads(_html.unescape(m.group(1)))
        for sec in page.sections:
            if sec not in record["sections"]:
                out.append(f"section {sec!r} missing in the browser")
            elif record["sections"][sec] <= 0:
                out.append(f"section {sec!r} has no height in the browser")
        for img in record["images"]:
            if not img["complete"] or img["naturalWidth"] <= 0:
                out.append(f"<img src={img['src']!r}> did not load (naturalWidth "
                           f"{img['naturalWidth']})")
        for url in record["resources"]:
            if not url.startswith(copy.as_uri()):
                out.append(f"the page fetched {url!r}, outside the folder")
        if len(record["images"]) != len(page.imgs):
            out.append(f"{len(record['images'])} images in the browser, {len(page.imgs)} in "
                       "the file")
        if shots is not None:
            shots.mkdir(parents=True, exist_ok=True)
            record["shots"] = {}
            for sec, height in record["sections"].items():
                only = (f"<style>body > *:not(#{sec}) {{ display: none !important; }} "
                        f"#{sec} {{ margin-top: 0; }}</style>")
                shot_html = copy / f"_shot_{sec}.html"
                shot_html.write_text(_with_head(text, only), encoding="utf-8")
                png = shots / f"{sec}.png"
                _chromium(chromium, profile, f"--window-size={WIDTH_PX},{max(height + 80, 200)}",
                          "--virtual-time-budget=10000", f"--screenshot={png}",
                          shot_html.as_uri())
                size = png_size(png) if png.is_file() else None
                if size is None:
                    out.append(f"no screenshot of section {sec!r}")
                else:
                    record["shots"][sec] = {"path": str(png), "size_px": list(size)}
    return out, record


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report_dir", type=Path, help="the report folder (holds index.html)")
    ap.add_argument("--shots", type=Path, help="write one screenshot per section here")
    ap.add_argument("--chromium", default=CHROMIUM, help=f"browser binary (default {CHROMIUM})")
    ap.add_argument("--static", action="store_true", help="only the checks without a browser")
    ap.add_argument("--json", type=Path, help="write the browser's record here")
    args = ap.parse_args(argv)
    if not (args.report_dir / "index.html").is_file():
        print(f"error: {args.report_dir}: no index.html (give the report folder)",
              file=sys.stderr)
        return 2
    problems, page = static_problems(args.report_dir)
    print(f"static: {len(page.sections)} sections ({', '.join(page.sections)}), "
          f"{len(page.imgs)} images")
    if not args.static:
        if not Path(args.chromium).is_file():
            print(f"error: no browser at {args.chromium} (apt-get install chromium, or "
                  "--static)", file=sys.stderr)
            return 2
        found, record = browser_problems(args.report_dir, page, args.shots, args.chromium)
        problems += found
        loaded = sum(1 for i in record.get("images", []) if i["naturalWidth"] > 0)
        print(f"browser: {len(record.get('sections', {}))} sections, {loaded} of "
              f"{len(record.get('images', []))} images loaded, "
              "no request outside the folder (network off)"
              if not found else "browser: see the problems below")
        for sec, shot in record.get("shots", {}).items():
            print(f"screenshot {sec}: {shot['path']} {shot['size_px'][0]}x{shot['size_px'][1]}")
        if args.json:
            args.json.write_text(json.dumps(record, indent=1))
    for p in problems:
        print(f"problem: {p}")
    print("report check: OK" if not problems else f"report check: {len(problems)} problem(s)")
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
