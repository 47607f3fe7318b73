#!/usr/bin/env python3
"""Checks report.html files in headless Chromium (docs/testing.md, "report.html").

For each report:
  1. the file itself: no <script>, no <link>, no http(s) reference, every <img> a data URI of a
     PNG, the number of <img> as expected (--images N, or --no-images);
  2. a copy with a checking script injected at the start of <head> is loaded with --dump-dom:
     the script records script errors (window 'error' events, also failed resource loads) and
     console.error calls, and at 'load' writes every image's natural size into the DOM, which
     this script reads back; Chromium's own log (--enable-logging=stderr) must hold no console
     message of the page either; the page must not be wider than the 1280 px window
     (document scrollWidth);
  3. the report itself is rendered to a PNG screenshot (--screenshot), which must be a PNG of
     the window's size.
Standard library only. Exit 0 when every report passes, 1 otherwise, 77 (skip) without Chromium.
"""
import argparse
import html
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile

CHECK_SCRIPT = """<script>
window.__idisimErrors = [];
window.addEventListener('error', function (e) {
  var what = e.message || (e.target && e.target.outerHTML ? e.target.outerHTML.slice(0, 120) : '?');
  window.__idisimErrors.push('error: ' + what);
}, true);
(function () {
  var original = console.error;
  console.error = function () {
    window.__idisimErrors.push('console.error: ' + Array.prototype.join.call(arguments, ' '));
    original.apply(console, arguments);
  };
})();
window.addEventListener('load', function () {
  var images = [];
  for (var i = 0; i < document.images.length; ++i) {
    var im = document.images[i];
    images.push({w: im.naturalWidth, h: im.naturalHeight, complete: im.complete});
  }
  var pre = document.createElement('pre');
  pre.id = 'idisim-check';
  pre.textContent = JSON.stringify({images: images, errors: window.__idisimErrors,
                                    width: document.documentElement.scrollWidth,
                                    window: window.innerWidth});
  document.body.appendChild(pre);
});
</script>
"""

WIDTH, HEIGHT = 1280, 2000


def chromium_args(chromium, profile):
    return [chromium, "--headless=new", "--no-sandbox", "--disable-gpu",
            "--disable-dev-shm-usage", "--no-first-run", "--no-default-browser-check",
            "--disable-extensions", "--disable-background-networking",
            "--user-data-dir=" + profile]


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    return struct.unpack(">II", head[16:24])


def static_checks(text, expect_images):
    problems = []
    low = text.lower()
    if "<script" in low:
        problems.append("the report contains a <script>")
    if "<link" in low:
        problems.append("the report contains a <link> (external stylesheet or font)")
    if re.search(r"""(src|href)\s*=\s*["']?\s*(https?:|//)""", low) or "url(http" in low:
        problems.append("the report refers to the network")
    srcs = re.findall(r"<img[^>]*\bsrc=\"([^\"]*)\"", text)
    n_img = len(re.findall(r"<img\b", low))
    if len(srcs) != n_img:
        problems.append("an <img> without a quoted src")
    for s in srcs:
        if not s.startswith("data:image/png;base64,"):
            problems.append("an <img> that is not an inline PNG: " + s[:60])
    if expect_images is not None and n_img != expect_images:
        problems.append("%d <img>, expected %d" % (n_img, expect_images))
    return problems, n_img


TAKEN = set()


def check(report, chromium, shots, expect_images, timeout):
    problems = []
    with open(report, encoding="utf-8") as f:
        text = f.read()
    p, n_img = static_checks(text, expect_images)
    problems += p
    work = tempfile.mkdtemp(prefix="idisim_report_check_")
    try:
        copy = os.path.join(work, "checked.html")
        at = text.lower().find("<head>")
        if at < 0:
            problems.append("no <head>")
            return problems, n_img
        with open(copy, "w", encoding="utf-8") as f:
            f.write(text[:at + 6] + "\n" + CHECK_SCRIPT + text[at + 6:])
        cmd = chromium_args(chromium, os.path.join(work, "profile1")) + [
            "--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000",
            "--hide-scrollbars", "--window-size=%d,%d" % (WIDTH, HEIGHT), "--dump-dom",
            "file://" + copy]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        m = re.search(r'<pre id="idisim-check">(.*?)</pre>', r.stdout, re.S)
        if r.returncode != 0 or not m:
            problems.append("chromium --dump-dom failed (exit %d): %s" %
                            (r.returncode, r.stderr.strip()[-600:]))
        else:
            result = json.loads(html.unescape(m.group(1)))
            for e in result["errors"]:
                problems.append("page error: " + e)
            # The page fits the window: no horizontal scrolling at 1280 px (issue 29).
            if result["width"] > result["window"]:
                problems.append("the page is %d px wide at a %d px window (horizontal overflow)"
                                % (result["width"], result["window"]))
            if len(result["images"]) != n_img:
                problems.append("the browser sees %d images, the file has %d" %
                                (len(result["images"]), n_img))
            for i, im in enumerate(result["images"]):
                if not (im["w"] > 0 and im["h"] > 0 and im["complete"]):
                    problems.append("image %d has natural size %dx%d (complete: %s)" %
                                    (i + 1, im["w"], im["h"], im["complete"]))
        for line in r.stderr.splitlines():
            if ":CONSOLE" in line and "checked.html" in line:
                problems.append("console message: " + line.strip())
        os.makedirs(shots, exist_ok=True)
        name = os.path.basename(os.path.dirname(os.path.abspath(report))) or "report"
        stem, k = name, 1
        while stem in TAKEN:
            k += 1
            stem = "%s_%d" % (name, k)
        TAKEN.add(stem)
        shot = os.path.join(shots, stem + ".png")
        if os.path.exists(shot):
            os.remove(shot)
        cmd = chromium_args(chromium, os.path.join(work, "profile2")) + [
            "--hide-scrollbars", "--window-size=%d,%d" % (WIDTH, HEIGHT),
            "--screenshot=" + shot, "file://" + os.path.abspath(report)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        size = png_size(shot) if os.path.exists(shot) else None
        if size is None:
            problems.append("no screenshot (exit %d): %s" % (r.returncode, r.stderr.strip()[-600:]))
        elif size != (WIDTH, HEIGHT):
            problems.append("screenshot is %dx%d, expected %dx%d" % (size + (WIDTH, HEIGHT)))
        else:
            print("check_reports: %s: screenshot %s (%d bytes)" %
                  (report, shot, os.path.getsize(shot)))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return problems, n_img


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reports", nargs="+", help="report.html files, each optionally as "
                    "PATH:N (expect N images) or PATH:+ (expect at least one)")
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--shots", required=True, help="directory for the screenshots")
    ap.add_argument("--timeout", type=float, default=120)
    a = ap.parse_args()
    if not (os.path.isfile(a.chromium) and os.access(a.chromium, os.X_OK)):
        print("check_reports: %s not found (Debian: apt-get install --no-install-recommends "
              "chromium; scripts/setup.sh installs it); skipped" % a.chromium, file=sys.stderr)
        return 77
    failed = 0
    for spec in a.reports:
        path, expect, at_least = spec, None, False
        m = re.match(r"^(.*):(\d+|\+)$", spec)
        if m:
            path = m.group(1)
            if m.group(2) == "+":
                at_least = True
            else:
                expect = int(m.group(2))
        problems, n_img = check(path, a.chromium, a.shots, expect, a.timeout)
        if at_least and n_img < 1:
            problems.append("no image, expected at least one")
        for p in problems:
            print("check_reports: %s: %s" % (path, p), file=sys.stderr)
        print("check_reports: %s: %d images, %s" % (path, n_img,
                                                    "FAILED" if problems else "ok"))
        failed += bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
