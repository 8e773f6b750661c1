"""Render a report.html with headless Chromium and print the path of the PNG screenshot.

    python experiments/report_screenshot.py runs/NAME/report.html [OUT.png] [--height PX]

The screenshot (1280 px wide, 4000 px tall unless --height says otherwise) is
written next to the report as ``report.png`` unless OUT.png is given. Chromium
runs with a throw-away profile, no network services and no sandbox (for
containers running as root). Without Chromium on the PATH, it says how to
install it and exits 2.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_browser() -> str | None:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(report: Path, png: Path, width: int = 1280, height: int = 4000,
               browser: str | None = None, timeout: float = 120.0) -> Path:
    """Render ``report`` into ``png`` with headless Chromium; return ``png``.

    Raises
    ------
    FileNotFoundError
        If no Chromium is installed or the report does not exist.
    RuntimeError
        If Chromium ran but wrote no screenshot.
    """
    report = Path(report).resolve()
    if not report.is_file():
        raise FileNotFoundError(f"no report at {report}")
    browser = browser or find_browser()
    if browser is None:
        raise FileNotFoundError("chromium is not installed")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="cosim-chromium-") as profile:
        command = [browser, "--headless", "--no-sandbox", "--disable-gpu",
                   "--disable-background-networking", "--disable-component-update",
                   "--disable-sync", "--no-first-run", "--hide-scrollbars",
                   f"--user-data-dir={profile}", f"--screenshot={png}",
                   f"--window-size={width},{height}", report.as_uri()]
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout,
                              check=False)
    if not png.is_file():
        raise RuntimeError(f"chromium wrote no screenshot (exit {done.returncode}):\n"
                           f"{done.stderr.strip()[-2000:]}")
    return png


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("report", type=Path, help="report.html")
    parser.add_argument("png", type=Path, nargs="?", help="output PNG (default: next to it)")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=4000)
    args = parser.parse_args(argv)
    browser = find_browser()
    if browser is None:
        print("chromium is not installed; on Debian or Ubuntu, as root:\n"
              "  apt-get update && apt-get install -y chromium", file=sys.stderr)
        return 2
    png = args.png or args.report.with_suffix(".png")
    try:
        path = screenshot(args.report, png, args.width, args.height, browser)
    except (FileNotFoundError, RuntimeError, subprocess.TimeoutExpired) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
