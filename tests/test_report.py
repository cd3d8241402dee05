"""The HTML range safety report (dispersion.report)."""

import base64
import json
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest

from conftest_post import make_run
from dispersion import report, stats

IMG = re.compile(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)" alt="[^"]*" id="fig-([a-z_]+)">')


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


@pytest.fixture(scope="module")
def full_report(tmp_path_factory):
    run = make_run(tmp_path_factory.mktemp("rep"), n=3000, rocket_name="<b>R&D</b>", site_name="Hisar <i>&</i> range")
    summary = stats.write_summary(run)
    path = report.write_report(run, summary)
    return run, path.read_text(encoding="utf-8")


def test_one_embedded_map_per_scenario(full_report):
    run, text = full_report
    found = dict((name, b64) for b64, name in IMG.findall(text))
    assert set(found) == {"apogee_histogram", "landing_main", "landing_drogue", "landing_ballistic"}
    for name, b64 in found.items():
        png = base64.b64decode(b64)
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        assert (run / "figures" / f"{name}.png").read_bytes() == png


def test_self_contained_and_offline(full_report):
    _, text = full_report
    assert "<script" not in text.lower()
    assert not re.search(r"https?://", text, re.I)
    p = _Tags()
    p.feed(text)
    for tag, attrs in p.tags:
        for key in ("src", "href"):
            if key in attrs:
                assert attrs[key].startswith("data:"), (tag, attrs)
    assert "@media print" in text and "size: A4" in text


def test_user_strings_escaped(full_report):
    _, text = full_report
    assert "<b>R&D</b>" not in text and "&lt;b&gt;R&amp;D&lt;/b&gt;" in text
    assert "<i>&</i>" not in text and "Hisar &lt;i&gt;&amp;&lt;/i&gt; range" in text


def test_order_and_contents(full_report):
    _, text = full_report
    marks = ["verdict go", "<h2>Run</h2>", "<h2>Nominal flight</h2>", "fig-apogee_histogram",
             "fig-landing_main", "What drives the landing distance", "Assumptions and limits"]
    pos = [text.index(m) for m in marks]
    assert pos == sorted(pos)
    for needle in ("98.9 %", "1 - exp(-9/2)", "14 CFR 101.29", "3-DoF", "zero angle of attack",
                   "Flat ground at pad elevation", "body drag neglected", "Clopper-Pearson",
                   "123456789012345678901234567890", "random", "2026-09-15T03:00:00Z", "wind_speed_scale"):
        assert needle in text, needle


def test_exports_written(full_report):
    run, _ = full_report
    assert (run / "landing.kml").exists() and (run / "landing.geojson").exists()


def test_no_go_and_no_boundary_verdicts(tmp_path):
    n = 500
    e = np.zeros(n)
    e[:50] = 30_000.0
    bad = make_run(tmp_path, n=n, landings={"ballistic": (e, np.zeros(n))}, run_id="bad")
    text = report.write_report(bad, exports=False).read_text()
    assert 'class="verdict nogo"' in text and "NO-GO ballistic" in text
    assert not (bad / "landing.kml").exists()
    nob = make_run(tmp_path, n=200, boundary=None, run_id="nob")
    text = report.write_report(nob).read_text()
    assert "no range boundary given" in text and 'class="verdict noboundary"' in text


def test_rail_exit_warning(tmp_path):
    run = make_run(tmp_path, n=100)
    m = json.loads((run / "manifest.json").read_text())
    m["nominal"]["rail_exit_speed_mps"] = 12.3
    (run / "manifest.json").write_text(json.dumps(m))
    text = report.write_report(run, exports=False).read_text()
    assert "12.3 m/s" in text and "WARNING: below 15 m/s" in text


def test_one_parachute_run_has_two_maps(tmp_path):
    run = make_run(tmp_path, n=300, scenarios=("main", "ballistic"))
    text = report.write_report(run).read_text()
    names = {name for _, name in IMG.findall(text)}
    assert names == {"apogee_histogram", "landing_main", "landing_ballistic"}


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(n=1, constant=True),
        dict(n=40, constant=True, inputs=()),
        dict(n=30, status=["nonfinite"] * 30),
        dict(n=200, landings={"main": (np.linspace(0, 500, 200), np.linspace(0, 1000, 200))}),
    ],
    ids=["single", "identical", "no-ok", "collinear"],
)
def test_degenerate_runs_render(tmp_path, kwargs):
    run = make_run(tmp_path, **kwargs)
    text = report.write_report(run).read_text()
    assert "<html" in text and "Assumptions and limits" in text


def test_chromium_renders(full_report, tmp_path):
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("chromium not on PATH")
    run, _ = full_report
    shot = tmp_path / "report.png"
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}", "--window-size=1000,3000",
           (run / "report.html").as_uri()]
    subprocess.run(cmd, capture_output=True, timeout=60, check=False)
    assert shot.exists() and shot.stat().st_size > 50_000
