"""report.html opens in headless Chromium with every image decoded (a real browser check)."""

import re
import shutil
import subprocess

from herdkit.paper.reproduce import reproduce

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_report_html_loads_every_image_in_chromium(tmp_path):
    # a required tool, not an optional one: the test fails (never skips) without it
    assert CHROMIUM is not None, "this test needs Debian's chromium: apt-get install chromium (.ci/run installs it)"
    res = reproduce(tmp_path / "paper", only="fig4,fig5,fig7,fig10a", quality="quick", progress=None)
    html = res.out / "report.html"
    n_embedded = html.read_text().count("<img ")
    assert n_embedded == len(res.figures) + 1 >= 4  # every figure, and fig10a's animation (a GIF)
    profile = tmp_path / "profile"
    cmd = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
        f"--user-data-dir={profile}", "--virtual-time-budget=5000", "--dump-dom", html.as_uri(),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    body = re.search(r"<body[^>]*>", proc.stdout)
    assert body, proc.stdout[:500]
    loaded = re.search(r'data-images-loaded="(\d+)"', body.group(0))
    total = re.search(r'data-images-total="(\d+)"', body.group(0))
    assert loaded and total, f"the page's load script did not run: {body.group(0)}"
    assert int(total.group(1)) == n_embedded
    assert int(loaded.group(1)) == n_embedded
