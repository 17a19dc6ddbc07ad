"""The exported pages in a real browser: Debian's Chromium, headless, driven over the DevTools
protocol (a websocket on 127.0.0.1; ``websockets`` comes with viser).

Each page is opened from a file with every host name unresolvable (``--host-resolver-rules``)
while the protocol's Network domain lists every request the page makes; the screenshot must
show the arm where fk and the page's camera put it. Skipped (with the reason) when
/usr/bin/chromium is missing: .ci/run installs it.
"""
from __future__ import annotations

import base64
import io
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import kinedyn as kd
from tests.conftest import PANDA_URDF, UR5_URDF, erd_urdf

pytest.importorskip("viser")
Image = pytest.importorskip("PIL.Image")
sync_client = pytest.importorskip("websockets.sync.client")

CHROMIUM = "/usr/bin/chromium"
pytestmark = pytest.mark.skipif(not os.access(CHROMIUM, os.X_OK),
                                reason=f"{CHROMIUM} is missing (apt-get install chromium; "
                                "CI's .ci/run installs it)")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         # WebGL on the CPU (SwiftShader): with --disable-gpu Chromium asks for this opt-in
         "--enable-unsafe-swiftshader",
         # nothing can be fetched: any host name fails to resolve
         "--host-resolver-rules=MAP * ~NOTFOUND"]
W, H = 800, 600
# The viewer's own overlays: the software-WebGL notice (top left), its menu button (top right).
MASKS = [(0, 0, 330, 160), (730, 0, W, 60)]


class Browser:
    """One headless Chromium with a fresh profile, and its first tab over the DevTools
    protocol."""

    def __init__(self):
        self.profile = tempfile.mkdtemp(prefix="kinedyn-chromium-")
        self.proc = subprocess.Popen([CHROMIUM, *FLAGS, f"--user-data-dir={self.profile}",
                                      f"--window-size={W},{H}", "--remote-debugging-port=0",
                                      "about:blank"], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        port_file = Path(self.profile) / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not (port_file.exists() and port_file.read_text().strip()):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                pytest.skip(f"{CHROMIUM} did not start (exit status {self.proc.poll()})")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30) as r:
            page = [t for t in json.load(r) if t["type"] == "page"][0]
        self.ws = sync_client.connect(page["webSocketDebuggerUrl"], max_size=None)
        self.events: list[dict] = []
        self._id = 0
        self.call("Network.enable")
        self.call("Page.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=W, height=H, deviceScaleFactor=1,
                  mobile=False)

    def call(self, method: str, **params) -> dict:
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv(timeout=120))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait(self, seconds: float) -> None:
        """Let the page run for ``seconds``, keeping the events it sends meanwhile."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            try:
                self.events.append(json.loads(self.ws.recv(timeout=left)))
            except TimeoutError:
                break

    def requests(self) -> list[str]:
        return [e["params"]["request"]["url"] for e in self.events
                if e.get("method") == "Network.requestWillBeSent"]

    def screenshot(self) -> np.ndarray:
        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)

    def close(self):
        try:
            self.ws.close()
        except Exception:
            pass
        self.proc.terminate()
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


@pytest.fixture
def browser():
    b = Browser()
    yield b
    b.close()


def _arm_pixels(img: np.ndarray) -> np.ndarray:
    """Pixels that differ from the background (the colour of the image's bottom row: the
    Panda's meshes are white, so darker-than-white would miss them), overlays masked."""
    bg = np.median(img[-1], axis=0)
    fg = np.abs(img - bg).max(axis=2) > 10
    for x0, y0, x1, y1 in MASKS:
        fg[y0:y1, x0:x1] = False
    return fg


def _settled(b: Browser, timeout: float = 120.0) -> np.ndarray:
    """The screenshot once the scene has loaded and faded in (two shots 3 s apart agree)."""
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        b.wait(3.0)
        img = b.screenshot()
        dark = _arm_pixels(img)
        if last is not None and dark.sum() > 2000 and np.mean(dark != last) < 0.002:
            return img
        last = dark
    Image.fromarray(img.astype(np.uint8)).save(Path(b.profile).parent / "kinedyn-last-shot.png")
    return img


def _project(cam: dict, p: np.ndarray) -> np.ndarray:
    """Pixel ``(u, v)`` of base-frame points ``(k, 3)`` through the page's perspective camera
    (vertical field of view ``fov``, the image's aspect)."""
    f = cam["look_at"] - cam["position"]
    f = f / np.linalg.norm(f)
    r = np.cross(f, cam["up"])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.atleast_2d(p) - cam["position"]
    x, y, z = d @ r, d @ u, d @ f
    focal = 0.5 * H / np.tan(0.5 * cam["fov"])
    return np.column_stack([0.5 * W + focal * x / z, 0.5 * H - focal * y / z])


def test_the_detector_sees_a_request(browser, tmp_path):
    """A page that does fetch something is caught (so an empty list below means something)."""
    page = tmp_path / "fetches.html"
    page.write_text('<html><body><img src="http://example.invalid/x.png">'
                    '<script>fetch("https://cdn.example.invalid/three.js")</script></body></html>')
    browser.call("Page.navigate", url=page.as_uri())
    browser.wait(2.0)
    urls = browser.requests()
    assert any(u.startswith("http://example.invalid") for u in urls), urls
    assert any(u.startswith("https://cdn.example.invalid") for u in urls), urls


@pytest.mark.parametrize("relpath, q", [
    (UR5_URDF, [0.4, -1.3, 1.6, -0.7, 1.2, 0.0]),
    (PANDA_URDF, [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, np.pi / 4]),
], ids=["ur5", "panda"])
def test_exported_page_renders_the_arm_offline(relpath, q, browser, tmp_path):
    from kinedyn.view._draw import default_camera

    robot = kd.Robot.from_urdf(erd_urdf(relpath))
    scene = kd.view.scene(robot, q, ground=False)  # the grid's lines would count as arm
    assert scene.meshes == "visual" and scene.success, scene.message
    cam = default_camera(scene, W, H)
    page = tmp_path / f"{robot.name}.html"
    scene.to_html(page, camera=cam)
    browser.call("Page.navigate", url=page.as_uri())
    img = _settled(browser)
    Image.fromarray(img.astype(np.uint8)).save(tmp_path / "shot.png")  # to look at on failure
    # no request but the page itself (and the data: URLs its script decodes)
    fetched = [u for u in browser.requests()
               if not (u == page.as_uri() or u.startswith(("data:", "blob:")))]
    assert fetched == []
    dark = _arm_pixels(img)
    assert dark.sum() > 5000, "the screenshot is blank"
    # the arm is where fk and the camera put it: its pixels lie within the projected link
    # origins and tool (grown by the meshes' size), and there is arm at each of them
    X = kd.link_poses(robot, np.asarray(q))
    pts = np.vstack([X[:, :3, 3], kd.fk(robot, np.asarray(q))[None, :3, 3]])
    uv = _project(cam, pts)
    z = (pts - cam["position"]) @ ((cam["look_at"] - cam["position"])
                                   / np.linalg.norm(cam["look_at"] - cam["position"]))
    grow = 0.5 * H / np.tan(0.5 * cam["fov"]) * 0.12 / z.min()  # 12 cm of mesh around a frame
    ys, xs = np.nonzero(dark)
    lo, hi = uv.min(axis=0) - grow, uv.max(axis=0) + grow
    inside = (xs >= lo[0]) & (xs <= hi[0]) & (ys >= lo[1]) & (ys <= hi[1])
    assert inside.mean() > 0.98, (lo, hi, xs.min(), xs.max(), ys.min(), ys.max())
    for (u, v), p in zip(uv, pts):
        if any(x0 <= u < x1 and y0 <= v < y1 for x0, y0, x1, y1 in MASKS):
            continue
        near = (np.abs(xs - u) < 25) & (np.abs(ys - v) < 25)
        assert near.any(), f"no arm drawn near frame at {p} (pixel {u:.0f}, {v:.0f})"
    # and the arm fills its box: not a few stray pixels
    assert dark[int(lo[1]):int(hi[1]), int(lo[0]):int(hi[0])].mean() > 0.08


@pytest.mark.skipif(not os.environ.get("KINEDYN_SAVE_FIGURES"),
                    reason="writes docs/figures/view-ur5.png: set KINEDYN_SAVE_FIGURES=1")
def test_readme_picture(browser):
    """docs/figures/view-ur5.png, the README's picture of the viewer (the software-WebGL
    notice removed from the page first)."""
    out = Path(__file__).resolve().parent.parent / "docs" / "figures" / "view-ur5.png"
    page = out.with_suffix(".html")
    try:
        kd.view.scene("ur5", [0.4, -1.3, 1.6, -0.7, 1.2, 0.0]).to_html(page)
        browser.call("Page.navigate", url=page.as_uri())
        _settled(browser)
        browser.call("Runtime.evaluate", expression=(
            "document.querySelectorAll('[class*=Notification]').forEach(e => e.remove())"))
        browser.wait(1.0)
        Image.fromarray(browser.screenshot().astype(np.uint8)).save(out)
    finally:
        page.unlink(missing_ok=True)
