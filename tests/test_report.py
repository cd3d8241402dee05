"""The HTML range safety report (dispersion.report)."""

import base64
import copy as _copy
import html as _html
import json
import os
import re
import shutil
import signal
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from test_stats import without_zone, without_zones

from dispersion import export, report, stats
from dispersion import motor as _motor
from dispersion.report.page import ZONES_VS_ELLIPSE

from conftest_post import make_run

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


# --------------------------------------------------------------- the report in a real browser
#
# Chromium prints report.html to PDF (A4, the report's @media print rules) and screenshots it;
# pdftotext (poppler-utils) reads the PDF back. Without them the test skips, unless
# DISPERSION_REQUIRE_CHROMIUM is set (.ci/run sets it): then a missing browser is a failure.

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage", "--hide-scrollbars"]
SHOT_W, SHOT_H = 1000, 1400
GO_BG, GO_INK = (0xE6, 0xF4, 0xEA), (0x0B, 0x5D, 0x1E)  # report.page._CSS .go background and text


def _tool(*names):
    for name in names:
        exe = shutil.which(name)
        if exe:
            return exe
    msg = f"{names[0]} not on PATH (Debian: apt-get install chromium poppler-utils)"
    if os.environ.get("DISPERSION_REQUIRE_CHROMIUM", "") not in ("", "0"):
        pytest.fail(msg + "; DISPERSION_REQUIRE_CHROMIUM is set, so this is a failure, not a skip")
    pytest.skip(msg + "; set DISPERSION_REQUIRE_CHROMIUM=1 to make this a failure")


def _run(cmd, log, timeout):
    """Run cmd in its own process group; kill the whole group when done or on timeout.

    Output goes to a file, not a pipe, so a helper process that outlives the browser cannot
    hold the test up. Returns (exit code or None on timeout, the output).
    """
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            rc = None
        finally:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()
    return rc, Path(log).read_text(errors="replace")


def _words(text):
    return " ".join(text.split())


def test_chromium_renders(full_report, tmp_path):
    chromium = _tool("chromium", "chromium-browser")
    pdftotext = _tool("pdftotext")
    pdfinfo = _tool("pdfinfo")
    run, _ = full_report
    pdf, shot = tmp_path / "report.pdf", tmp_path / "report.png"
    cmd = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
           "--no-pdf-header-footer", f"--print-to-pdf={pdf}",
           f"--screenshot={shot}", f"--window-size={SHOT_W},{SHOT_H}", (run / "report.html").as_uri()]
    rc, log = _run(cmd, tmp_path / "chromium.log", timeout=90)
    tail = "\n".join(line for line in log.splitlines() if "dbus" not in line)[-3000:]
    assert rc is not None, f"chromium did not finish in 90 s (killed); its output:\n{tail}"
    assert rc == 0, f"chromium exited with {rc}; its output:\n{tail}"
    assert pdf.is_file() and shot.is_file(), f"chromium wrote no PDF or no screenshot; its output:\n{tail}"

    # A4, and a sane number of pages: page 1, a new page per scenario (3) and for the sensitivity.
    info = subprocess.run([pdfinfo, pdf], capture_output=True, text=True, timeout=60, check=True).stdout
    pages = int(re.search(r"^Pages:\s+(\d+)", info, re.M).group(1))
    assert 5 <= pages <= 12, info
    assert re.search(r"^Page size:.*\(A4\)", info, re.M), info

    def text(*page_range):
        args = [pdftotext, "-enc", "UTF-8", *page_range, str(pdf), "-"]
        return _words(subprocess.run(args, capture_output=True, text=True, timeout=60, check=True).stdout)

    first, whole = text("-f", "1", "-l", "1"), text()
    # What the officer reads first: title (user strings shown as text, not markup), the verdict and
    # its threshold, the per-scenario lines, on page 1.
    for needle in ("Range safety report: <b>R&D</b> at Hisar <i>&</i> range", "3,000 simulated rockets",
                   "GO: landing outside the range boundary is demonstrated unlikely",
                   "must not exceed 1.0e-03",
                   "go main: 0 of 3000 landings outside the range",
                   "go drogue: 0 of 3000 landings outside the range",
                   "go ballistic: 0 of 3000 landings outside the range"):
        assert needle in first, (needle, first[:1500])
    assert "NO-GO" not in whole and "NO VERDICT" not in whole
    marks = ["Run Rocket <b>R&D</b>", "Nominal flight", "Landing: main parachute (nominal)",
             "Landing: drogue only (main fails)", "Landing: ballistic (no parachute)",
             "What drives the landing distance", "Assumptions and limits", "Clopper-Pearson"]
    pos = [whole.find(m) for m in marks]
    assert -1 not in pos and pos == sorted(pos), dict(zip(marks, pos))

    # The screenshot is not blank, and the verdict box is drawn: a wide GO-green box near the top
    # with the verdict's dark green text inside it.
    img = matplotlib.image.imread(shot)
    assert img.shape[:2] == (SHOT_H, SHOT_W), img.shape
    rgb = np.round(img[..., :3] * 255).astype(int)
    gray = rgb.mean(axis=-1)
    assert gray.std() > 0.05 * 255 and (gray < 250).mean() > 0.05, "screenshot is (nearly) blank"
    bg = np.all(np.abs(rgb - GO_BG) <= 3, axis=-1)
    ys, xs = np.nonzero(bg)
    assert ys.size > 20_000, "no GO verdict box (its background colour) in the screenshot"
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    assert y0 < 400 and 50 < y1 - y0 < 400 and x1 - x0 > 0.7 * SHOT_W, (y0, y1, x0, x1)
    box = rgb[y0:y1, x0:x1]
    assert bg[y0:y1, x0:x1].mean() > 0.5, "the verdict background is not one box"
    ink = np.all(np.abs(box - GO_INK) <= 40, axis=-1).mean()
    assert ink > 0.01 and box.mean(axis=-1).std() > 0.05 * 255, f"verdict box looks empty (ink {ink:.3f})"


def test_a_scenario_with_failed_descents_says_so(tmp_path):
    import numpy as np

    from dispersion import report, stats

    from conftest_post import make_run

    n = 300
    ballistic = np.array(["ok"] * n, dtype=object)
    ballistic[:7] = "nonfinite"
    run = make_run(tmp_path, n=n, landing_status={"ballistic": ballistic})
    report.write_report(run, stats.summarize(run), exports=False)
    text = (run / "report.html").read_text()
    assert "7 rockets have no landing in this scenario (7 nonfinite)" in text
    assert text.count("rockets have no landing in this scenario") == 1


def test_report_shows_the_static_margin_of_the_attitude_model(real_run):
    """SPEC 3.5: the officer sees the static margin; the embedded rocket flies the attitude
    model, and its nominal margin is the manifest's."""
    _, manifest, text = real_run
    margin = manifest["nominal"]["rail_exit_stability_cal"]
    assert 1.0 < margin < 10.0
    assert f"Static margin</td><td>{margin:.2f} calibers at rail exit" in text
    assert f"Nominal static margin at rail exit: {margin:.2f} calibers" in text


# --------------------------------------------------- the inputs flown (SPEC 3.5; issue 9, 1 and 4)
#
# On a real run of the embedded default (thesis rocket at Aksaray). Tests marked "needs: ..." read
# keys that runner / stats write (manifest["wind"], manifest["inputs"], summary boundary_margin_m);
# the others inject those keys themselves, so they test the report alone.

HOSTILE = "<img src=x onerror=alert(1)>&"


@pytest.fixture(scope="module")
def real_run(default_run):
    """conftest's session run of the embedded default (30 rockets, report included): read only,
    the tests that change it copy it."""
    run = default_run
    return run, json.loads((run / "manifest.json").read_text()), (run / "report.html").read_text()


def _row(text, first_cell):
    """The HTML of the table row whose first cell is exactly first_cell (escaped)."""
    m = re.search(r"<tr><td class='l'>" + re.escape(first_cell) + r"</td>.*?</tr>", text)
    assert m, f"no table row for {first_cell!r}"
    return m.group(0)


def _cells(row):
    return [_html.unescape(re.sub(r"<[^>]+>", "", c)) for c in re.findall(r"<td[^>]*>(.*?)</td>", row)]


def test_report_shows_motor_rail_parachutes(real_run):
    run, manifest, text = real_run
    rcfg, site = manifest["rocket"]["config"], manifest["site"]["config"]
    m = _motor.load_motor(rcfg["motor"]["file"])
    assert m.name == "M1845"
    assert f"<b>{m.name}</b> from <span class='mono'>AeroTech_M1845NT.eng</span>" in text
    assert f"total impulse {m.total_impulse_ns:,.0f} N s (class M), burn time {m.burn_time_s:.2f} s" in text
    assert f"propellant {m.propellant_mass_kg:.3f} kg (from the motor file)" in text
    launch = site["launch"]
    assert f"Rail length</td><td>{launch['rail_length_m']:g} m</td>" in text
    assert f"Rail elevation</td><td>{launch['elevation_deg']:g} deg from horizontal" in text
    assert f"Rail azimuth</td><td>{launch['azimuth_deg']:g} deg clockwise from true north" in text
    drogue, main = _cells(_row(text, "drogue")), _cells(_row(text, "main"))
    assert drogue == ["drogue", f"{rcfg['drogue']['cds_m2']:g}", "at apogee",
                      f"{rcfg['drogue']['delay_s']:g}", "instant"]
    assert main == ["main", f"{rcfg['main']['cds_m2']:g}",
                    f"descending through {rcfg['main']['deploy_altitude_m']:g} m above the pad",
                    f"{rcfg['main']['delay_s']:g}", f"{rcfg['main']['inflation_time_s']:g}"]
    assert (drogue[1], main[1]) == ("0.7", "6.5")


def test_report_shows_each_uncertainty_with_its_size(real_run):
    _, manifest, text = real_run
    entries = manifest["rocket"]["config"]["uncertainty"] + manifest["site"]["config"]["uncertainty"]
    # 13 in the files (the thrust misalignment among them) and its implicit uniform azimuth
    assert len(entries) == len(manifest["uncertainty"]) == 14
    for u in entries:
        cells = _cells(_row(text, u["name"]))
        assert cells[2] == u["dist"], cells
        if u["dist"] in ("normal", "rayleigh"):
            assert cells[4].startswith(f"sigma {u['std']:g}"), cells
        else:
            assert cells[4].startswith(f"{u['low']:g} .. {u['high']:g}"), cells
    # units and the relative size of a scale factor
    assert _cells(_row(text, "thrust_scale"))[3:5] == ["1 (nominal)", "sigma 0.03 (1-sigma 3 %)"]
    assert _cells(_row(text, "dry_mass_kg"))[3:5] == ["24.4 kg (nominal)", "sigma 0.3 kg"]
    assert _cells(_row(text, "drogue_delay_s"))[4] == "0.5 .. 2 s"
    assert _cells(_row(text, "rail_elevation_deg"))[3:6] == ["85 deg (nominal)", "sigma 1 deg", "truncated above 90 deg"]
    assert _cells(_row(text, "cd_scale"))[5] == "truncated to 0.7 .. 1.3"


def test_report_lists_the_boundary_vertices(real_run):
    _, manifest, text = real_run
    site = manifest["site"]["config"]
    east, north = stats.boundary_enu(site)
    for i, (lat, lon) in enumerate(site["boundary_deg"]):
        assert (f"<tr><td>{i + 1}</td><td>{lat:.6f}</td><td>{lon:.6f}</td>"
                f"<td>{east[i]:,.0f}</td><td>{north[i]:,.0f}</td></tr>") in text
    assert "4 vertices, WGS84" in text


def test_report_states_what_wall_time_and_the_limits_mean(real_run):
    _, manifest, text = real_run
    assert f"Wall time</td><td>{manifest['wall_time_s']:.1f} s flying the chunks" in text
    assert "excludes loading the inputs, the nominal flight" in text
    # stats.verdict counts a rocket without an ok landing as outside; the text must say so
    assert "left out of every\nstatistic" not in text and "left out of every statistic" not in text
    assert "every rocket flown without such a landing is counted as landing outside the range" in text


def _inject(run, manifest, summary, name=HOSTILE):
    """Give an old-format real run the agreed new keys, as runner and stats will write them."""
    m = _copy.deepcopy(manifest)
    z = [-28.0, 18.0, 74.0, 552.0, 920.0, 1259.0, 2130.0, 3324.0, 4686.0, 5600.0]
    m["wind"] = {
        "description": f"sounding {name}", "source": "file", "kind": "sounding",
        "path": f"/x/{name}.txt", "sha256": "ab" * 32,
        "station": {"id": "LTAC", "number": "17130", "name": name, "latitude_deg": 39.95,
                    "longitude_deg": 32.88, "elevation_m": 891.0, "time": "2026-09-15T00:00Z"},
        "header": f"altitude_m,speed_mps,from_deg {name}", "top_agl_m": 5600.0, "bottom_agl_m": -28.0,
        "profile": {"height_agl_m": z, "speed_mps": [3.1, 3.6, 4.1, 6.2, 7.2, 7.7, 9.8, 12.9, 17.0, 19.5],
                    "from_deg": [340, 335, 330, 315, 310, 305, 295, 285, 275, 270],
                    "temperature_k": [290.5, 292.3, 292.1, 287.8, 284.3, 281.3, 274.5, 266.0, 255.8, 249.1],
                    "pressure_pa": None},
        "warnings": [f"station 17130 is 185 km from the site {name}"],
    }
    m["warnings"] = [f"station 17130 is 185 km from the site {name}", "manifest only"]
    m["inputs"] = [{"role": name, "path": f"/x/{name}", "copy": f"inputs/{name}", "sha256": "cd" * 32}]
    (run / "manifest.json").write_text(json.dumps(m))
    s = _copy.deepcopy(summary)
    s["warnings"] = ["manifest only", "summary only"]
    s["landing"]["main"]["boundary_margin_m"] = {"ellipse_99": 1234.4, "three_sigma": -20.2}
    s["landing"]["drogue"]["boundary_margin_m"] = {"ellipse_99": None, "three_sigma": 5000.0}
    s["landing"]["ballistic"].pop("boundary_margin_m", None)  # as in a run before the key existed
    return m, s


def test_report_shows_injected_wind_margins_warnings(real_run, tmp_path):
    src, manifest, _ = real_run
    run = tmp_path / "r"
    shutil.copytree(src, run)
    m, s = _inject(run, manifest, stats.read_summary(src), name="Ankara Central")
    text = report.write_report(run, s, exports=False).read_text()
    # the wind: source, station, table rows taken from the profile, and the plot
    assert "--wind file (replaces the site's wind for this run): <span class='mono'>Ankara Central.txt</span>, sha256 abababababab (sounding)" in text
    assert "17130 LTAC Ankara Central: 39.9500 N, 32.8800 E, elevation 891 m" in text
    assert "2026-09-15T00:00Z" in text
    prof = m["wind"]["profile"]
    apo = s["apogee_altitude_m"]["max"]
    assert 3324 < apo * 1.15 < 4686  # so the table goes to the first level above 1.15 x apogee
    for i in range(9):
        z = prof["height_agl_m"][i]
        row = re.search(r"<tr><td>" + re.escape(f"{z:,.0f}") + r"[^<]*</td>.*?</tr>", text)
        assert row, z
        assert _cells(row.group(0))[1:] == [f"{prof['speed_mps'][i]:.1f}", f"{prof['from_deg'][i]:.0f}",
                                           f"{prof['temperature_k'][i]:.1f}"]
    assert "<tr><td>5,600" not in text  # thinned: not beyond the first level above the plot's top
    assert "-28 (below the pad)" in text and "4,686 (above the highest apogee)" in text
    found = dict((name, b64) for b64, name in IMG.findall(text))
    assert "wind_profile" in found
    assert (run / "figures" / "wind_profile.png").read_bytes() == base64.b64decode(found["wind_profile"])
    # margins in the scenario sections, negative flagged
    assert "<td>1,234</td><td class='cross'>-20 CROSSES THE BOUNDARY</td>" in text
    assert "<td>n/a</td><td>5,000</td>" in text
    assert text.count("smallest distance to the range boundary") == 2
    assert "Distance from the ellipses to the range boundary: not recorded" in text  # ballistic
    # warnings near the top, deduplicated, from the manifest, the summary and the wind record
    box = re.search(r"<div class='inputwarn'><b>Input warnings.*?</div>", text).group(0)
    items = re.findall(r"<li>(.*?)</li>", box)
    # the real run flew the embedded demonstration inputs: said first (issue 23 item 5)
    assert items[0].startswith("This run flew the embedded demonstration rocket and site")
    assert items[1:] == ["station 17130 is 185 km from the site Ankara Central", "manifest only", "summary only"]
    assert text.index("class='inputwarn'") < text.index("<h2>Run</h2>")
    assert text.index('class="verdict') < text.index("class='inputwarn'")


def test_new_sections_escape_user_strings(real_run, tmp_path):
    src, manifest, _ = real_run
    run = tmp_path / "r"
    shutil.copytree(src, run)
    _, s = _inject(run, manifest, stats.read_summary(src))
    text = report.write_report(run, s, exports=False).read_text()
    assert "<img src=x" not in text
    esc = _html.escape(HOSTILE, quote=True)
    # station name, header, wind file name, description, warnings, input file role/path/copy
    assert text.count(esc) >= 8, text.count(esc)
    assert "<script" not in text.lower() and not re.search(r"https?://", text)


def test_old_manifest_renders_with_not_recorded_lines(real_run, tmp_path):
    """A run written before these keys existed: every new section says what is missing."""
    src, manifest, _ = real_run
    run = tmp_path / "old"
    shutil.copytree(src, run)
    m = _copy.deepcopy(manifest)
    for key in ("wind", "inputs", "warnings"):
        m.pop(key, None)
    for key in ("default", "demonstration"):
        m["rocket"].pop(key, None)
        m["site"].pop(key, None)
    (run / "manifest.json").write_text(json.dumps(m))
    s = stats.read_summary(src)
    s.pop("warnings", None)
    for key in ("rocket", "site"):
        for flag in ("default", "demonstration"):
            s[key].pop(flag, None)
    for blk in s["landing"].values():
        blk.pop("boundary_margin_m", None)
    text = report.write_report(run, s, exports=False).read_text()
    assert "The wind profile flown is not recorded for this run" in text
    assert "Copies of the input files: not recorded for this run" in text
    assert "Input warnings: not recorded for this run" in text
    assert text.count("Distance from the ellipses to the range boundary: not recorded") == 3
    assert "fig-wind_profile" not in text
    # the inputs kept in the resolved configs still show
    assert "<b>M1845</b>" in text and "Rail length</td><td>6 m</td>" in text


def test_synthetic_minimal_manifest_renders(tmp_path):
    """The oldest manifests (no resolved configs at all) still render."""
    run = make_run(tmp_path, n=100)
    text = report.write_report(run, exports=False).read_text()
    for needle in ("Rocket inputs: not recorded", "Launch rail: not recorded", "Parachutes: not recorded",
                   "their sizes are not recorded", "The wind profile flown is not recorded"):
        assert needle in text, needle
    assert "38.460000" in text  # the boundary is in the site config of every manifest


# needs: runner's manifest["wind"] (helper "wind") and manifest["inputs"] (helper "operations"),
# stats' boundary_margin_m (helper "boundary"). Fails until those land, by design.

def test_real_run_with_a_wind_file_shows_what_was_flown(tmp_path):
    from dispersion import cli

    wind_csv = Path(__file__).parent / "data" / "wind" / "hisar-september.csv"
    assert cli.main(["run", "-n", "10", "--seed", "2", "--out", str(tmp_path), "--run-id", "w",
                     "--wind", str(wind_csv)]) == 0
    run = tmp_path / "w"
    manifest = json.loads((run / "manifest.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    text = (run / "report.html").read_text()
    assert "wind" in manifest, "manifest['wind'] missing: helper 'wind' has not landed"
    assert "inputs" in manifest, "manifest['inputs'] missing: helper 'operations' has not landed"
    w = manifest["wind"]
    assert w["source"] == "file" and w["kind"] == "profile"
    assert "hisar-september.csv" in text and f"sha256 {w['sha256'][:12]}" in text
    if w.get("header"):
        assert _html.escape(w["header"], quote=True).replace("\n", "<br>") in text
    prof = w["profile"]
    first = [i for i, z in enumerate(prof["height_agl_m"]) if z >= 0][0]
    z = prof["height_agl_m"][first]
    row = re.search(r"<tr><td>(<b>)?" + re.escape(f"{z:,.0f}") + r"(</b>)?</td>.*?</tr>", text).group(0)
    assert _cells(row)[1:3] == [f"{prof['speed_mps'][first]:.1f}", f"{prof['from_deg'][first] % 360:.0f}"]
    assert "fig-wind_profile" in text and (run / "figures" / "wind_profile.png").is_file()
    assert "read from the run&#x27;s copy" in text  # the motor facts come from inputs/
    for s in summary["scenarios"]:
        mg = summary["landing"][s]["boundary_margin_m"]
        assert mg is not None, s
        for key in ("ellipse_99", "three_sigma"):
            v = mg[key]
            assert f"<td>{v:,.0f}</td>" in text or f"<td class='cross'>{v:,.0f} CROSSES" in text, (s, key, v)


def test_failed_rockets_are_said_to_count_as_outside(tmp_path):
    """stats.verdict counts a rocket without an ok landing as outside; the warnings say so."""
    status = np.array(["ok"] * 200, dtype=object)
    status[:4] = "nonfinite"
    run = make_run(tmp_path, n=200, status=status)
    text = report.write_report(run, exports=False).read_text()
    assert ("4 rockets without an ok ascent are left out of the statistics but counted as landing "
            "outside the range in the go / no-go verdict") in text
    assert "counting the 4 rockets without a landing as outside" in text  # the verdict's own line


# ------------------------------------------------------------------------------ landing zones

_ZONE_HEAD = "zone: holds at least this share of future landings"


def _zone_table(text, s):
    """The zone table of scenario s's section: its rows as lists of cell texts."""
    label = export.SCENARIO_LABELS[s]
    sec = text[text.index(f"Landing: {label}"):]
    sec = sec[:sec.index("</section>")]
    table = sec[sec.index(_ZONE_HEAD):]
    table = table[:table.index("</table>")]
    return [re.findall(r"<td[^>]*>(.*?)</td>", row) for row in table.split("<tr>")[1:]]


def test_zones_table_margin_and_sentence(full_report):
    run, text = full_report
    summary = json.loads((run / "summary.json").read_text())
    assert "14 CFR 101.29" in ZONES_VS_ELLIPSE and "95 % confidence" in ZONES_VS_ELLIPSE
    # the sentence is in the landing-zones section, before the first scenario
    at = text.index(ZONES_VS_ELLIPSE)
    assert text.index("<h2>Landing zones</h2>") < at < text.index("fig-landing_main")
    assert text.count(_ZONE_HEAD) == 3
    assert text.count("<th>99 % zone</th>") == 3
    assert text.count("green shaded areas are the landing zones") == 3
    for s in ("main", "drogue", "ballistic"):
        blk = summary["landing"][s]
        rows = _zone_table(text, s)
        assert [r[0] for r in rows] == ["50 %", "90 %", "95 %", "99 %"]
        for row, z in zip(rows, blk["zones"]):
            e = next(e for e in blk["ellipses"] if e["p"] == z["p"])
            assert row == ["%.0f %%" % (100 * z["p"]), "95 %", f"{z['area_m2'] / 1e6:,.3f}",
                           f"{np.pi * e['semi_major_m'] * e['semi_minor_m'] / 1e6:,.3f}",
                           f"{100 * z['containment_in_sample']:.2f} %", str(z["polygon_count"])]
        z99 = next(z for z in blk["zones"] if z["p"] == 0.99)
        m = blk["boundary_margin_m"]
        cells = f"<td>{m['ellipse_99']:,.0f}</td><td>{m['three_sigma']:,.0f}</td><td>{z99['boundary_margin_m']:,.0f}</td>"
        assert cells in text
    # the maps draw the zones: green pixels in the close-up
    png = matplotlib.image.imread(run / "figures" / "landing_main.png")[..., :3]
    green = (png[..., 1] > png[..., 0] + 0.08) & (png[..., 1] > png[..., 2] + 0.08)
    assert green.mean() > 0.005


def test_report_without_zones_or_a_99_zone(tmp_path):
    run = make_run(tmp_path, n=400)  # about 200 calibrate: no 99 % zone (299 needed)
    summary = stats.write_summary(run)
    text = report.write_report(run, summary).read_text()
    for s in ("main", "drogue", "ballistic"):
        rows = _zone_table(text, s)
        assert rows[-1][0] == "99 %" and rows[-1][2].startswith("no zone: too few landings for a zone holding 99%")
        assert "no zone: " not in "".join(rows[0])
    assert text.count("<td>no zone (see below)</td>") == 3
    # an old summary (no zones) and a zone marked unavailable in the zones list: no crash
    old = report.write_report(run, without_zones(summary), exports=False).read_text()
    assert old.count("Landing zones: not recorded for this run") == 3 and _ZONE_HEAD not in old
    assert "green shaded areas" not in old and old.count("<td>not recorded</td>") == 3
    assert ZONES_VS_ELLIPSE not in old
    legacy = without_zone(summary, "main", 0.5, legacy=True)
    text = report.write_report(run, legacy).read_text()
    assert _zone_table(text, "main")[0][2] == "no zone: too few landings (test)"
