"""Screenshot a rerun recording as a person sees it: the web viewer in headless Chromium.

Serves the recording with ``rerun FILE --web-viewer`` (WebGL), opens the viewer in Debian's
Chromium through Playwright with software GL (SwiftShader), waits for the wasm viewer to draw
(about a minute under the software rasterizer), then saves a PNG. The server is stopped by its
pid. Run through ``scripts/rerun_screenshot.sh``, which installs Chromium and Playwright.

Usage: python scripts/rerun_screenshot.py FILE.rrd OUT.png [--wait-s 90] [--size 1600x1000]
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

from playwright.sync_api import sync_playwright

BROWSER_ARGS = [
    "--no-sandbox",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
]


def wait_for_http(url: str, timeout_s: float) -> None:
    """Return once ``url`` answers; raise TimeoutError after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2.0):
                return
        except OSError:
            time.sleep(0.5)
    raise TimeoutError(f"the web viewer at {url} did not answer in {timeout_s:.0f} s")


def screenshot(rrd: Path, out: Path, *, wait_s: float, size: tuple[int, int], ports) -> None:
    """Serve ``rrd``, open it in headless Chromium, wait ``wait_s``, save ``out``."""
    rerun = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    http_port, grpc_port = ports
    server = subprocess.Popen(
        [rerun, str(rrd), "--web-viewer", "--bind", "127.0.0.1", "--renderer", "webgl"]
        + ["--web-viewer-port", str(http_port), "--port", str(grpc_port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # the venv's `rerun` runs the real binary as a child: stop both
    )
    proxy = f"rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy"
    url = f"http://127.0.0.1:{http_port}/?url={proxy}&renderer=webgl"
    try:
        time.sleep(1.0)
        if server.poll() is not None:
            raise RuntimeError(
                f"rerun could not serve {rrd} (ports {http_port}, {grpc_port} taken?)"
            )
        wait_for_http(f"http://127.0.0.1:{http_port}/", 30.0)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=BROWSER_ARGS)
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.goto(url)
            time.sleep(wait_s)
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
            browser.close()
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # its own group, which it leads
        server.wait(timeout=10.0)


def main() -> int:
    """Parse the arguments and take the screenshot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rrd", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--wait-s", type=float, default=90.0, help="time for the viewer to draw")
    parser.add_argument("--size", default="1600x1000", help="the window, WIDTHxHEIGHT")
    parser.add_argument("--ports", default="9190,9977", help="HTTP and gRPC ports, on 127.0.0.1")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    http_port, grpc_port = (int(v) for v in args.ports.split(","))
    screenshot(
        args.rrd, args.out, wait_s=args.wait_s, size=(width, height), ports=(http_port, grpc_port)
    )
    print(f"screenshot {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
