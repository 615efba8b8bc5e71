"""The documentation site (`bash scripts/docs.sh` -> build/docs; issue 29).

The built index page and a gallery page open in Debian's headless Chromium with no script
error, with their text, and (the gallery page) with its figures loaded and drawn; every
internal link and image of every page resolves to a file of the site, and every #fragment to
an id on the target page. scripts/test.sh builds the site before pytest; without a build
these tests are skipped (CI always has one: docs.sh runs first and fails the run on a warning).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import numpy as np
import pytest
from matplotlib.image import imread

# builds, executables, processes or signals: not in the fast loop (pytest -m 'not system')
pytestmark = pytest.mark.system

ROOT = Path(__file__).resolve().parents[2]
SITE = ROOT / "build" / "docs"


@pytest.fixture(scope="module")
def site() -> Path:
    if not (SITE / "index.html").is_file():
        if os.environ.get("CI"):
            pytest.fail("build/docs/index.html is missing: scripts/test.sh runs scripts/docs.sh")
        pytest.skip("no documentation build (bash scripts/docs.sh)")
    return SITE


class _Page(HTMLParser):
    """Links, image sources and ids of one page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.links: list[str] = []
        self.ids: set[str] = set()
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(str(a["id"]))
        if tag == "a" and a.get("name"):
            self.ids.add(str(a["name"]))
        for key in ("href", "src"):
            if a.get(key) and tag in ("a", "img", "link", "script"):
                self.links.append(str(a[key]))

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def test_every_internal_link_resolves(site):
    # the pages (the theme ships Jinja templates named .html among its static files)
    pages = sorted(p for p in site.rglob("*.html") if p.relative_to(site).parts[0] != "_static")
    assert len(pages) > 50  # the guide, the API reference and the gallery
    parsed = {p.resolve(): _parse(p) for p in pages}
    broken = []
    checked = 0
    for path, page in parsed.items():
        for link in page.links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith("data:"):
                continue  # external
            target = (path.parent / unquote(parts.path)).resolve() if parts.path else path
            checked += 1
            if not target.exists():
                broken.append(f"{path.relative_to(site.resolve())}: {link}")
                continue
            if target.is_dir():
                target = target / "index.html"
            if parts.fragment and target.suffix == ".html":
                ids = parsed[target].ids if target in parsed else _parse(target).ids
                if unquote(parts.fragment) not in ids:
                    broken.append(f"{path.relative_to(site.resolve())}: {link} (no such id)")
    assert checked > 1000
    assert not broken, "\n".join(broken[:40])


def test_the_site_has_the_guide_the_api_and_the_gallery(site):
    index = " ".join(_parse(site / "index.html").text)
    for title in ("Getting started", "Dynamic load-carrying capacity", "API reference"):
        assert title in index
    gallery = sorted((site / "gallery").glob("plot_*.html"))
    assert len(gallery) >= 8
    for page in gallery:  # each ran and shows at least one figure
        assert re.search(r"<img[^>]+sphx-glr-single-img|sphx-glr-multi-img", page.read_text())
    api = " ".join(_parse(site / "api.html").text)  # the re-exports, linked to their modules
    for name in ("find_dlcc", "simulate", "load_robot", "Robot", "SDRE"):
        assert name in api
    dlcc = (site / "api" / "cablerobot.dlcc.html").read_text()
    assert 'id="cablerobot.dlcc.find_dlcc"' in dlcc and "tolerance" in dlcc


_PROBE = """<script>
window.__errors = [];
window.addEventListener('error', function (e) { window.__errors.push(String(e.message || e)); }, true);
window.addEventListener('unhandledrejection', function (e) { window.__errors.push(String(e.reason)); });
window.addEventListener('load', function () {
  setTimeout(function () {
    var imgs = Array.prototype.slice.call(document.images);
    var r = {errors: window.__errors,
             images: imgs.length,
             drawn: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length,
             text: document.body.innerText.length,
             h1: (document.querySelector('h1') || {}).innerText || ''};
    document.title = 'DOCS' + JSON.stringify(r);
  }, 500);
});
</script>"""

_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--window-size=1200,900"]


def _chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("CI"):
        pytest.fail("chromium is missing: scripts/setup.sh installs it")
    pytest.skip("no chromium")


def _open(page: Path, tmp_path: Path) -> tuple[dict, np.ndarray]:
    """The page's report from headless Chromium (script errors, images, text) and a screenshot.
    The probe goes into a copy beside the page, so that its relative links still resolve."""
    browser = _chromium()
    env = dict(os.environ, HOME=str(tmp_path))
    probe = page.with_name(f".probe-{os.getpid()}-{page.name}")
    html = page.read_text(encoding="utf-8")
    probe.write_text(html.replace("<head>", "<head>" + _PROBE, 1), encoding="utf-8")
    try:
        dom = subprocess.run(
            [
                browser,
                *_FLAGS,
                "--virtual-time-budget=10000",
                "--enable-logging=stderr",
                "--dump-dom",
                probe.as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=180,
            env=env,
        )
    finally:
        probe.unlink()
    match = re.search(r"<title>DOCS(.*?)</title>", dom.stdout, re.S)
    assert match, f"the page did not report: {dom.stderr[-2000:]}"
    report = json.loads(match.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert "Uncaught" not in dom.stderr, dom.stderr[-2000:]
    shot = tmp_path / "shot.png"
    subprocess.run(
        [browser, *_FLAGS, f"--screenshot={shot}", page.as_uri()],
        capture_output=True,
        timeout=180,
        env=env,
        check=True,
    )
    return report, imread(str(shot))


def test_index_page_opens_in_a_headless_browser(site, tmp_path):
    report, img = _open(site / "index.html", tmp_path)
    assert report["errors"] == []
    assert report["h1"].startswith("cablerobot")
    assert report["text"] > 500
    assert img[..., :3].std() > 0.02  # not one colour


def test_gallery_page_opens_with_its_figures(site, tmp_path):
    report, img = _open(site / "gallery" / "plot_01_first_simulation.html", tmp_path)
    assert report["errors"] == []
    assert "first closed-loop simulation" in report["h1"]
    assert report["images"] >= 1 and report["drawn"] == report["images"]
    assert img[..., :3].std() > 0.02
