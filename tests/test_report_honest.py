"""Nothing a range officer reads may mislead (issue 23, items 3, 5, 6 and 7 in part): the wind
as flown in the report's table and plot, the embedded demonstration inputs said in the verdict,
and a weather-member run's span, nominal member and per-member verdicts."""

import copy
import html
import json
import re
import shutil

import numpy as np
import pytest

from dispersion import cli, report
from dispersion.report import figures


@pytest.fixture(scope="module")
def demo_run(default_run):
    """The embedded demonstration inputs (thesis rocket at Aksaray: a 4 m/s power law at 10 m):
    conftest's session run (30 rockets, report included), read only; the tests copy it."""
    run = default_run
    return (run, json.loads((run / "manifest.json").read_text()),
            json.loads((run / "summary.json").read_text()), (run / "report.html").read_text())


def _wind_table(text):
    """The wind flown table's rows as lists of cell texts (the table after "Wind flown")."""
    part = text[text.index("<h3>Wind flown</h3>"):]
    table = re.search(r"<table><tr><th>height above pad \[m\]</th>.*?</table>", part).group(0)
    rows = re.findall(r"<tr>(<td.*?)</tr>", table)
    return [[html.unescape(re.sub(r"<[^>]+>", "", c)) for c in re.findall(r"<td[^>]*>(.*?)</td>", r)]
            for r in rows]


# --- item 3: the wind table and plot -----------------------------------------------------------

def test_wind_table_shows_the_reference_wind_and_the_ground(demo_run):
    """4 m/s at 10 m is in the table, and the rows near the ground step 0, 1, 2, 5, 10, 20, 50 m,
    not 0 then 100 m."""
    _, manifest, _, text = demo_run
    rows = _wind_table(text)
    heights = [r[0] for r in rows]
    assert heights[:7] == ["0", "1", "2", "5", "10 (reference height)", "20", "50"], heights
    ref = rows[4]
    assert ref[1] == "4.0" and ref[2] == "300"
    assert 15 <= len(rows) <= 45  # printable
    assert "the reference height of the power law" in text


def test_wind_plot_draws_the_power_law_not_a_chord(demo_run):
    """The plotted speed below 100 m follows 4 (h / 10)^0.14 (within 0.07 m/s: the recorded
    heights' chords), not a straight line from 0 at the pad to 5.5 m/s at 100 m."""
    _, manifest, summary, _ = demo_run
    prof = figures.wind_profile(manifest)
    fig = figures.wind_figure(prof, summary, manifest["wind"])
    line = fig.axes[0].lines[0]
    speed, z = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    figures.pyplot().close(fig)
    near = (z >= 1.0) & (z <= 100.0)
    assert near.sum() >= 10
    np.testing.assert_allclose(speed[near], 4.0 * (z[near] / 10.0) ** 0.14, atol=0.07)


def test_old_profile_without_nodes_still_renders(demo_run, tmp_path):
    """A run recorded before ``profile["node"]`` (even steps only) still gets its table and plot."""
    src, manifest, summary, _ = demo_run
    run = tmp_path / "old"
    shutil.copytree(src, run)
    m = copy.deepcopy(manifest)
    prof = m["wind"]["profile"]
    keep = [i for i, n in enumerate(prof.pop("node")) if n == "step"]
    for k in ("height_agl_m", "speed_mps", "from_deg"):
        prof[k] = [prof[k][i] for i in keep]
    (run / "manifest.json").write_text(json.dumps(m))
    text = report.write_report(run, summary, exports=False).read_text()
    heights = [r[0] for r in _wind_table(text)]
    assert heights[0] == "0" and float(heights[1].replace(",", "")) >= 100 and "fig-wind_profile" in text
    assert "reference height" not in "".join(heights)


# --- item 5: the embedded demonstration inputs ----------------------------------------------------

def _verdict(text):
    return re.search(r'<div class="verdict [a-z]+">.*?</div>', text, re.S).group(0)


def _rerender(src, tmp_path, manifest, summary, edit):
    """The run copied, its manifest and summary passed through ``edit(m, s)``, the report again."""
    run = tmp_path / "copy"
    shutil.copytree(src, run)
    m, s = copy.deepcopy(manifest), copy.deepcopy(summary)
    edit(m, s)
    (run / "manifest.json").write_text(json.dumps(m))
    return report.write_report(run, s, exports=False).read_text()


def test_demonstration_inputs_are_said_in_the_verdict_and_the_warnings(demo_run):
    _, manifest, summary, text = demo_run
    assert manifest["rocket"]["default"] and manifest["site"]["default"]
    verdict = _verdict(text)
    assert "DEMONSTRATION INPUTS" in verdict
    assert "the embedded demonstration rocket and site" in verdict
    assert "not a real rocket&#x27;s or range&#x27;s" in verdict
    assert "Input warnings: none" not in text and "Input warnings: not recorded" not in text
    box = re.search(r"<div class='inputwarn'><b>Input warnings.*?</div>", text).group(0)
    first = re.findall(r"<li>(.*?)</li>", box)[0]
    assert "embedded demonstration rocket and site" in first
    assert "boundary" in first and "parachutes" in first and "dry mass" in first


def test_own_inputs_get_no_demonstration_words(demo_run, tmp_path):
    src, manifest, summary, _ = demo_run

    def own(m, s):
        for d in (m["rocket"], m["site"], s["rocket"], s["site"]):
            d["default"] = d["demonstration"] = False
        m["warnings"], s["warnings"], m["wind"]["warnings"] = [], [], []

    text = _rerender(src, tmp_path, manifest, summary, own)
    assert "DEMONSTRATION" not in text and "demonstration" not in _verdict(text)
    assert "Input warnings: none." in text


def test_a_demonstration_site_alone_is_said(demo_run, tmp_path):
    src, manifest, summary, _ = demo_run

    def site_only(m, s):
        for d in (m["rocket"], s["rocket"]):
            d["default"] = d["demonstration"] = False

    text = _rerender(src, tmp_path, manifest, summary, site_only)
    verdict = _verdict(text)
    assert "the embedded demonstration site" in verdict and "rocket and site" not in verdict
    assert "range boundary" in verdict and "dry mass" not in verdict


def test_old_run_of_demonstration_inputs_still_says_so(demo_run, tmp_path):
    """A run recorded before its input warnings were: the demonstration inputs are still said."""
    src, manifest, summary, _ = demo_run

    def old(m, s):
        m.pop("warnings")
        m["wind"].pop("warnings")
        s.pop("warnings")

    text = _rerender(src, tmp_path, manifest, summary, old)
    box = re.search(r"<div class='inputwarn'><b>Input warnings.*?</div>", text).group(0)
    items = re.findall(r"<li>(.*?)</li>", box)
    assert items[0].startswith("This run flew the embedded demonstration rocket and site")
    assert items[1] == "Other input warnings: not recorded for this run (written by an older version)."


@pytest.mark.slow
def test_a_copy_of_the_demonstration_site_is_the_demonstration(tmp_path, capsys):
    """sites/aksaray.toml is the embedded site byte for byte: named by its path it is still the
    demonstration (the manifest's ``demonstration``, by content), though not the built-in
    default file; an edited copy is the user's own."""
    from pathlib import Path

    shipped = Path(__file__).resolve().parents[1] / "sites" / "aksaray.toml"
    edited = tmp_path / "my-range.toml"
    edited.write_text(shipped.read_text().replace("speed_mps = 4.0", "speed_mps = 4.5", 1))
    assert "speed_mps = 4.5" in edited.read_text()
    for site, demo in ((shipped, True), (edited, False)):
        run_id = "copy" if demo else "edited"
        assert cli.main(["run", "-n", "20", "--seed", "1", "--out", str(tmp_path), "--run-id",
                         run_id, str(Path(__file__).resolve().parents[1] / "configs" /
                                     "thesis-rocket.toml"), str(site)]) == 0
        capsys.readouterr()
        m = json.loads((tmp_path / run_id / "manifest.json").read_text())
        assert m["site"]["default"] is False and m["site"]["demonstration"] is demo
        verdict = _verdict((tmp_path / run_id / "report.html").read_text())
        said = "embedded demonstration site" in verdict or "rocket and site" in verdict
        assert said == demo
