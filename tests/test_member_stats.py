"""Weather members as uncertainty (issue 12 item 3): the split of each spread into the part
between the members and the part within them (stats.summarize's ``wind_members``), its text line
and its report section.

A member run is simulated: the parts of a run get a ``wind_member`` column (and, for a real run,
their new SHA-256 in the manifest) and the manifest a ``wind.members`` block of the interface the
runner writes. Every expected value is computed again here with numpy from the same rows.
"""

import json
import math
import shutil

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dispersion import cli, config, report, rundir, stats
from dispersion.report import figures
from dispersion.report.text import length
from dispersion.stats import member_split

from conftest_post import frame, make_run

SPLIT = ("between", "within", "total")


def _numpy_split(x, labels):
    """Population within, between and total covariance of points x (n, d) grouped by labels."""
    x = np.asarray(x, dtype=float).reshape(len(labels), -1)
    mean = x.mean(axis=0)
    between = np.zeros((x.shape[1], x.shape[1]))
    within = np.zeros_like(between)
    for g in np.unique(labels):
        xg = x[labels == g]
        dev = xg.mean(axis=0) - mean
        between += len(xg) * np.outer(dev, dev)
        within += (xg - xg.mean(axis=0)).T @ (xg - xg.mean(axis=0))
    return within / len(x), between / len(x), np.cov(x.T, ddof=0).reshape(between.shape)


def _add_members(run, label_of, block=None):
    """Rewrite the run's parts with a ``wind_member`` column (``label_of(frame_of_part)`` gives the
    labels), record each rewritten part's SHA-256 in the manifest, and add ``block`` as
    ``manifest["wind"]["members"]``."""
    manifest = json.loads((run / "manifest.json").read_text())
    chunks = {c["file"].rsplit("/", 1)[-1]: c for c in manifest["chunks"]}
    for path in rundir.sample_files(run):
        table = pq.read_table(path)
        labels = np.asarray(label_of(table.to_pandas()), dtype=str)
        pq.write_table(table.append_column(rundir.MEMBER_COLUMN, pa.array(labels)), path)
        chunks[path.name]["sha256"] = rundir.file_sha256(path)
    if block is not None:
        wind = manifest.get("wind") if isinstance(manifest.get("wind"), dict) else {}
        manifest["wind"] = {**wind, "members": block}
    (run / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return run


def _block(labels, heights, speed, from_deg, nominal=0, kind="time", window=True):
    """A ``manifest["wind"]["members"]`` block of the runner's interface, envelope from numpy."""
    speed, from_deg = np.asarray(speed, float), np.asarray(from_deg, float)
    east = -speed * np.sin(np.radians(from_deg))
    north = -speed * np.cos(np.radians(from_deg))
    mean_from = np.degrees(np.arctan2(-east.mean(axis=0), -north.mean(axis=0))) % 360.0
    r = np.hypot(np.sin(np.radians(from_deg)).mean(axis=0), np.cos(np.radians(from_deg)).mean(axis=0))
    q = np.quantile(speed, [0.0, 0.1, 0.5, 0.9, 1.0], axis=0)
    return {
        "kind": kind, "count": len(labels), "labels": list(labels), "nominal": labels[nominal],
        "window": [labels[0], labels[-1]] if window else None, "sources": ["/data/weather/euroc.nc"],
        "profiles": {"height_agl_m": list(heights), "speed_mps": speed.tolist(),
                     "from_deg": from_deg.tolist(), "temperature_k": None},
        "envelope": {"height_agl_m": list(heights), "speed_min_mps": q[0].tolist(),
                     "speed_p10_mps": q[1].tolist(), "speed_median_mps": q[2].tolist(),
                     "speed_p90_mps": q[3].tolist(), "speed_max_mps": q[4].tolist(),
                     "mean_from_deg": mean_from.tolist(),
                     "direction_spread_deg": np.degrees(np.sqrt(-2 * np.log(np.clip(r, 1e-12, 1)))).tolist()},
    }


# ------------------------------------------------------------------ the decomposition itself


@pytest.mark.parametrize("d", [1, 2])
def test_streamed_decomposition_matches_numpy(d):
    """Per-member moments streamed in uneven batches give numpy's within and between covariance,
    and within + between is the population covariance of all points (the law holds exactly)."""
    rng = np.random.default_rng(4)
    n, labels_all = 3001, np.array([f"m{k}" for k in range(7)])
    labels = labels_all[rng.integers(0, 7, n)]
    offset = {g: rng.normal(0, 50, d) for g in labels_all}
    x = np.array([offset[g] for g in labels]) + rng.normal(0, 20, (n, d)) * rng.uniform(0.5, 2, d) + 1e4
    acc = member_split.MemberMoments(d)
    for lo, hi in [(0, 1), (1, 700), (700, 701), (701, 2400), (2400, n)]:
        acc.add(*member_split.member_codes(labels[lo:hi]), x[lo:hi] if d > 1 else x[lo:hi, 0])
    dec = stats.member_decomposition(acc.n, acc.mean, acc.m2)
    within, between, total = _numpy_split(x, labels)
    assert dec["n"] == n
    np.testing.assert_allclose(dec["within"], within, rtol=1e-10)
    np.testing.assert_allclose(dec["between"], between, rtol=1e-10)
    np.testing.assert_allclose(dec["total"], total, rtol=1e-10)
    np.testing.assert_allclose(dec["mean"], x.mean(axis=0), rtol=1e-12)


def test_rows_without_a_label_are_left_out():
    acc = member_split.MemberMoments(1)
    acc.add(*member_split.member_codes(np.array(["a", "", "b", "a"])), np.array([1.0, 100.0, 3.0, 2.0]))
    assert acc.labels == ["a", "b"] and acc.n.tolist() == [2, 1]
    assert acc.member_mean("a")[1].tolist() == [1.5] and acc.member_mean("x") == (0, None)
    assert stats.member_decomposition(acc.n, acc.mean, acc.m2)["n"] == 3
    empty = member_split.MemberMoments(2)
    assert stats.member_decomposition(empty.n, empty.mean, empty.m2) is None


def test_largest_separation_of_many_points_uses_the_hull_exactly():
    rng = np.random.default_rng(0)
    p = rng.normal(0, 100, (500, 2))
    brute = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1)).max()
    assert member_split.max_separation(p) == pytest.approx(brute, rel=1e-12)
    t = rng.uniform(-3, 7, 300)  # collinear: no hull
    line = np.column_stack([2 + 3 * t, -1 + 4 * t])
    assert member_split.max_separation(line) == pytest.approx(5 * (t.max() - t.min()), rel=1e-9)
    assert member_split.max_separation(p[:1]) == 0.0


# ------------------------------------------------------------- summarize on synthetic runs

M = 5
LABELS = [f"2023-10-13T{10 + k:02d}:00:00Z" for k in range(M)]


def _member_of(f):
    return np.array(LABELS)[f["sample_id"].to_numpy() % M]


def test_between_fraction_is_one_when_each_member_lands_on_one_point(tmp_path):
    """Landing points exactly at their member's mean: nothing varies within a member."""
    n = 1000
    centres = np.array([[1200.0, -300.0], [900.0, 400.0], [-200.0, 150.0], [50.0, -900.0], [600.0, 0.0]])
    idx = np.arange(n) % M
    run = _add_members(make_run(tmp_path, n=n, landings={"main": (centres[idx, 0], centres[idx, 1])}),
                       _member_of)
    blk = stats.summarize(run)["wind_members"]["landing"]["main"]
    assert blk["between_fraction"] == pytest.approx(1.0, abs=1e-12)
    assert blk["within_rms_m"] == pytest.approx(0.0, abs=1e-6)
    assert blk["between_rms_m"] == pytest.approx(blk["total_rms_m"], rel=1e-12)
    got = {m["label"]: (m["mean_east_m"], m["mean_north_m"]) for m in blk["members"]}
    for k, label in enumerate(LABELS):
        assert got[label] == pytest.approx(tuple(centres[k]), abs=1e-9)
    brute = np.sqrt(((centres[:, None] - centres[None]) ** 2).sum(-1)).max()
    assert blk["member_separation_m"] == pytest.approx(brute, rel=1e-12)


def test_between_fraction_is_near_zero_when_members_do_not_matter(tmp_path):
    """Labels drawn independently of the flight: the member means differ by sampling noise
    only, whose expected share of the variance is about (M - 1) / N = 0.002 here; 0.02 is ten
    times that."""
    n = 2000
    rng = np.random.default_rng(9)
    draw = dict(zip(range(n), np.array(LABELS)[rng.integers(0, M, n)]))
    run = _add_members(make_run(tmp_path, n=n), lambda f: [draw[i] for i in f["sample_id"]])
    wm = stats.summarize(run)["wind_members"]
    for s in ("main", "drogue", "ballistic"):
        assert wm["landing"][s]["between_fraction"] < 0.02, s
        assert wm["landing"][s]["within_rms_m"] > 0.95 * wm["landing"][s]["total_rms_m"]
    assert wm["apogee_altitude_m"]["between_fraction"] < 0.02


def test_member_labels_without_a_manifest_block_degrade(tmp_path):
    """Parts with the column but a manifest without ``wind.members``: the labels come from the
    samples, the manifest's keys are None, a note says so, and the report still renders."""
    run = _add_members(make_run(tmp_path, n=200), _member_of)
    summary = stats.write_summary(run)
    wm = summary["wind_members"]
    assert wm["labels"] == sorted(LABELS) and wm["count"] == M
    assert wm["kind"] is None and wm["envelope"] is None and wm["nominal"] is None
    assert wm["rockets_per_member"] == {label: 40 for label in LABELS}
    assert any("no wind.members" in note for note in wm["notes"])
    text = report.write_report(run, summary, exports=False).read_text()
    assert "<h2 class=\"scenario\">Weather members</h2>" in text
    assert "fig-wind_members" not in text and "wind profiles: not recorded" in text
    assert "the 5 weather members" in text


# ------------------------------------------------- end to end: a real run given members


@pytest.fixture(scope="module")
def member_run(tmp_path_factory):
    """A real 40-rocket run in two chunks, and a copy of it given four members: each rocket's
    member is a band of its main-parachute landing east coordinate (so the members matter),
    and the member profiles are the run's wind scaled by 0.6 ... 1.5."""
    out = tmp_path_factory.mktemp("members")
    # the default rocket without its thrust-misalignment spread, whose impact scatter would
    # blur the bands' cloud in north as much as in east
    default = config.default_rocket_path()
    rocket = out / "rocket.toml"
    rocket.write_text("".join(
        line.replace('"motors/', f'"{default.parent / "motors"}/')
        for line in default.read_text().splitlines(keepends=True)
        if not line.startswith("thrust_misalignment_deg")))
    assert cli.main(["run", str(rocket), "-n", "40", "--seed", "5", "--chunk-size", "20",
                     "--out", str(out), "--run-id", "plain", "--no-report"]) == 0
    plain = out / "plain"
    run = out / "members"
    shutil.copytree(plain, run)
    east = frame(plain)["landing_main_east_m"].to_numpy()
    edges = np.nanquantile(east, [0.2, 0.45, 0.8])  # unequal members: 8, 10, 14, 8 rockets
    labels = [f"2023-10-13T{h:02d}:00:00Z" for h in (8, 11, 14, 17)]  # 3-hourly steps

    def label_of(f):
        return np.array(labels)[np.searchsorted(edges, f["landing_main_east_m"].to_numpy())]

    prof = json.loads((plain / "manifest.json").read_text())["wind"]["profile"]
    heights = np.asarray(prof["height_agl_m"], float)
    scale = np.array([0.6, 0.9, 1.2, 1.5])[:, None]
    speed = scale * np.asarray(prof["speed_mps"], float)[None, :]
    from_deg = (np.asarray(prof["from_deg"], float)[None, :] + 25.0 * scale) % 360.0
    block = _block(labels, heights, speed, from_deg, nominal=1)
    # the parts changed: a manifest still holding their old hashes must be told apart
    _add_members(run, label_of, block)
    return plain, run, labels


def test_rewritten_parts_match_their_recorded_hashes(member_run, tmp_path):
    plain, run, _ = member_run
    assert rundir.verify_parts(run) == []
    stale = tmp_path / "stale"
    shutil.copytree(run, stale)
    shutil.copy(plain / "manifest.json", stale / "manifest.json")
    assert len(rundir.verify_parts(stale)) == 2  # both parts: bytes changed since written


def test_member_statistics_match_numpy_on_the_same_rows(member_run):
    _, run, labels = member_run
    summary = stats.summarize(run)
    wm = summary["wind_members"]
    f = frame(run)
    member = f[rundir.MEMBER_COLUMN].to_numpy().astype(str)
    assert wm["count"] == 4 and wm["kind"] == "time" and wm["labels"] == labels
    assert wm["nominal"] == labels[1] and wm["window"] == [labels[0], labels[-1]]
    block = json.loads((run / "manifest.json").read_text())["wind"]["members"]
    assert wm["envelope"] == block["envelope"]
    assert wm["rockets_per_member"] == {lab: int((member == lab).sum()) for lab in labels}
    ok = (f["status"] == "ok").to_numpy()
    a = f["apogee_altitude_m"].to_numpy()
    m = ok & np.isfinite(a)
    within, between, total = _numpy_split(a[m], member[m])
    ap = wm["apogee_altitude_m"]
    assert ap["n"] == int(m.sum())
    for key, var in zip(SPLIT, (between, within, total)):
        assert ap[f"{key}_std_m"] == pytest.approx(math.sqrt(var[0, 0]), rel=1e-9), key
    assert ap["between_fraction"] == pytest.approx(between[0, 0] / total[0, 0], rel=1e-9)
    assert ap["total_std_m"] == pytest.approx(np.std(a[m]), rel=1e-12)
    for s in summary["scenarios"]:
        e, n = f[f"landing_{s}_east_m"].to_numpy(), f[f"landing_{s}_north_m"].to_numpy()
        m = ok & (f[f"landing_{s}_status"] == "ok").to_numpy() & np.isfinite(e) & np.isfinite(n)
        x = np.column_stack([e[m], n[m]])
        within, between, total = _numpy_split(x, member[m])
        blk = wm["landing"][s]
        assert blk["n"] == summary["landing"][s]["n"] == int(m.sum())
        for key, cov in zip(SPLIT, (between, within, total)):
            assert blk[f"{key}_rms_m"] == pytest.approx(math.sqrt(np.trace(cov)), rel=1e-9), (s, key)
        assert blk["between_fraction"] == pytest.approx(np.trace(between) / np.trace(total), rel=1e-9)
        lam = np.sort(np.linalg.eigvalsh(between))[::-1]
        assert blk["between_semi_major_m"] == pytest.approx(math.sqrt(lam[0]), rel=1e-9)
        assert blk["between_semi_minor_m"] == pytest.approx(math.sqrt(lam[1]), rel=1e-6, abs=1e-6)
        means = pd.DataFrame(x, columns=["e", "n"]).groupby(member[m]).agg(["mean", "size"])
        assert [r["label"] for r in blk["members"]] == [lab for lab in labels if lab in means.index]
        for r in blk["members"]:
            assert r["n"] == means.loc[r["label"], ("e", "size")]
            assert r["mean_east_m"] == pytest.approx(means.loc[r["label"], ("e", "mean")], rel=1e-12)
            assert r["mean_north_m"] == pytest.approx(means.loc[r["label"], ("n", "mean")], rel=1e-12)
    # the members are bands of the main landing's east coordinate: they must matter there
    assert wm["landing"]["main"]["between_fraction"] > 0.5


def test_a_run_without_members_is_unchanged(member_run):
    """The plain run has no ``wind_members``, and the member run's summary is the plain one's
    plus that key alone (the same rockets, only labelled)."""
    plain, run, _ = member_run
    before = stats.summarize(plain)
    after = stats.summarize(run)
    assert "wind_members" not in before
    assert "wind members" not in stats.format_summary(before)
    wm = after.pop("wind_members")
    assert after == before
    text = stats.format_summary({**after, "wind_members": wm})
    assert "wind members: 4 time steps (2023-10-13T08:00:00Z to 2023-10-13T17:00:00Z)" in text
    main = wm["landing"]["main"]
    assert (f"main {100 * main['between_fraction']:.0f} % (between {main['between_rms_m']:.0f} m rms, "
            f"within {main['within_rms_m']:.0f} m rms)") in text


def test_report_has_the_weather_members_section(member_run):
    plain, run, labels = member_run
    summary = stats.write_summary(run)
    text = report.write_report(run, summary, exports=False).read_text()
    wm = summary["wind_members"]
    assert "<h2 class=\"scenario\">Weather members</h2>" in text
    assert "fig-wind_members" in text and (run / "figures" / "wind_members.png").is_file()
    assert "Across the 4 time steps (every 3 h) of the window 2023-10-13T08:00:00Z to 2023-10-13T17:00:00Z:" in text
    main = wm["landing"]["main"]
    assert (f"within one time step, the other uncertainties spread it {length(main['within_rms_m'])} "
            "rms") in text
    assert f"The members explain {100 * main['between_fraction']:.0f} % of the spread" in text
    assert f"<td class='l'>{labels[1]} (nominal)</td>" in text
    assert "Weather members</td><td>The 4 time steps (every 3 h)" in text  # the run facts
    # section order: after the landing zones, before the sensitivity
    assert text.index("Landing zones") < text.index("Weather members</h2>") < text.index("What drives")
    plain_text = report.write_report(plain, stats.write_summary(plain), exports=False).read_text()
    assert "Weather members" not in plain_text and "fig-wind_members" not in plain_text


def test_member_maps_differ_from_plain_maps_only_by_the_member_marks(member_run):
    """The landing maps of a member run carry the member means (drawn pixels differ); the
    figure helpers accept a run without members unchanged."""
    plain, run, _ = member_run
    summary = stats.summarize(run)
    blk = summary["landing"]["main"]
    pts = stats.sample_points(run, "landing_main_east_m", "landing_main_north_m", 500, n_valid=blk["n"])
    with_marks = figures.png_bytes(figures.map_figure("main", blk, pts, None, summary["wind_members"]["landing"]["main"]))
    without = figures.png_bytes(figures.map_figure("main", blk, pts, None))
    assert with_marks != without
    assert figures.png_bytes(figures.map_figure("main", blk, pts, None, None)) == without


def test_members_figure_degrades_to_what_is_recorded(member_run):
    """Profiles without an envelope, or an envelope without profiles: a figure of what is there;
    neither: no figure (the section says so)."""
    _, run, _ = member_run
    summary = stats.summarize(run)
    block = json.loads((run / "manifest.json").read_text())["wind"]["members"]
    wm = summary["wind_members"]
    no_env = {k: v for k, v in wm.items() if k != "envelope"}
    for w, b in ((wm, {}), (no_env, {"profiles": block["profiles"]}), (wm, block)):
        fig = figures.members_figure(w, b, summary)
        assert fig is not None
        assert figures.png_bytes(fig)[:8] == b"\x89PNG\r\n\x1a\n"
    assert figures.members_figure(no_env, {}, summary) is None


def test_each_member_counts_its_landings_outside_the_range(member_run, tmp_path):
    """Per member: the ok landings outside the boundary, their Clopper-Pearson bound, and the
    worst member; a tight boundary around the pad puts some of every scenario outside."""
    from dispersion import boundary
    _, run, labels = member_run
    tight = tmp_path / "tight"
    shutil.copytree(run, tight)
    manifest = json.loads((tight / "manifest.json").read_text())
    cfg = manifest["site"]["config"]
    lat, lon = cfg["latitude_deg"], cfg["longitude_deg"]
    d = 0.004  # about 450 m north-south, 350 m east-west
    cfg["boundary_deg"] = [[lat + d, lon - d], [lat + d, lon + d], [lat - d, lon + d],
                           [lat - d, lon - d]]
    (tight / "manifest.json").write_text(json.dumps(manifest, indent=2))
    summary = stats.summarize(tight)
    f = frame(tight)
    member = f[rundir.MEMBER_COLUMN].to_numpy().astype(str)
    poly = boundary.polygon(stats.boundary_enu(cfg))
    ok = (f["status"] == "ok").to_numpy()
    worst_seen = 0
    for s in summary["scenarios"]:
        e, n = f[f"landing_{s}_east_m"].to_numpy(), f[f"landing_{s}_north_m"].to_numpy()
        m = ok & (f[f"landing_{s}_status"] == "ok").to_numpy() & np.isfinite(e) & np.isfinite(n)
        out = ~boundary.contains(poly, e[m], n[m])
        blk = summary["wind_members"]["landing"][s]
        by = {r["label"]: r for r in blk["members"]}
        for lab in labels:
            sel = member[m] == lab
            r = by[lab]
            assert r["outside_count"] == int(out[sel].sum()), (s, lab)
            assert r["outside_upper_95"] == pytest.approx(
                stats.clopper_pearson_upper(r["outside_count"], int(sel.sum())), rel=1e-12)
        assert sum(r["outside_count"] for r in blk["members"]) == \
            summary["landing"][s]["outside_range"]["count"]
        worst = blk["worst_member"]
        top = max(blk["members"], key=lambda r: (r["outside_upper_95"], r["outside_count"]))
        assert worst["label"] == top["label"] and worst["upper_95"] == top["outside_upper_95"]
        worst_seen = max(worst_seen, worst["outside_count"])
    assert worst_seen > 0  # the tight boundary does leave landings outside
    text = report.write_report(tight, stats.write_summary(tight), exports=False).read_text()
    assert "Most landings outside the range:" in text and "for that member alone" in text


# ------------------------------------- the verdict of a member run (issue 23 item 6)


def _verdict_box(text):
    import re
    return re.search(r'<div class="verdict [a-z]+">.*?</div>', text, re.S).group(0)


def _with_manifest(run, tmp_path, edit, name="edited"):
    """A copy of the run whose manifest ``edit(manifest)`` changed."""
    copy = tmp_path / name
    shutil.copytree(run, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    edit(manifest)
    (copy / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return copy


def test_verdict_box_states_the_members_span_and_the_nominal_member(member_run, tmp_path):
    """The members' first and last time and the length between, that the verdict is over all of
    them together, and the nominal member with what chose it."""
    _, run, labels = member_run
    chosen = _with_manifest(run, tmp_path, lambda m: m.update(wind_time=labels[1]))
    summary = stats.summarize(chosen)
    box = _verdict_box(report.write_report(chosen, summary, exports=False).read_text())
    assert ("Across the 4 time steps (every 3 h) from 2023-10-13T08:00:00Z to 2023-10-13T17:00:00Z: "
            "a span of 9 h.") in box
    assert "This verdict counts the rockets of every member together" in box
    assert f"Nominal flight: <b>{labels[1]}</b>, chosen by <code>--wind-time</code> {labels[1]}" in box
    # no --wind-time: the first member, and the report says that it may not be the planned hour
    first = {**summary, "wind_members": {**summary["wind_members"], "nominal": labels[0]}}
    text = report.write_report(run, first, exports=False).read_text()
    assert (f"Nominal flight: <b>{labels[0]}</b>, the first member: no <code>--wind-time</code> was given"
            in _verdict_box(text))
    assert f"The nominal flight (the section Nominal flight) flew <b>{labels[0]}</b>, the first member" in text


def test_span_in_words():
    from dispersion.report import weather_members as wmod
    hours = [f"2023-10-{d}T{h:02d}:00:00Z" for d in (12, 13, 14, 15) for h in range(8, 19)]
    t = wmod._time_steps(hours)
    assert (t["times"], t["spans"], t["first"], t["last"]) == (44, 4, hours[0], hours[-1])
    assert wmod._duration(t["span_h"]) == "3 days 10 h"
    assert [wmod._duration(h) for h in (0.5, 1.0, 24.0, 49.25)] == ["30 min", "1 h", "1 day", "2 days 1 h 15 min"]


def test_each_time_step_gets_its_own_verdict(member_run, tmp_path):
    """Against the run's threshold, each time step's own bound (its rockets without an ok landing
    counted as outside, as in the run's verdict) in the members table, and the count of GO ones
    in the verdict box; the caveat that each bound holds for its time step alone."""
    import re

    from dispersion import boundary
    _, run, labels = member_run

    def tight(m):
        cfg = m["site"]["config"]
        lat, lon, d = cfg["latitude_deg"], cfg["longitude_deg"], 0.02  # about 2.2 km north-south
        cfg["boundary_deg"] = [[lat + d, lon - d], [lat + d, lon + d], [lat - d, lon + d], [lat - d, lon - d]]

    run = _with_manifest(run, tmp_path, tight)
    summary = stats.summarize(run)
    max_outside = 0.45
    f = frame(run)
    member = f[rundir.MEMBER_COLUMN].to_numpy().astype(str)
    cfg = json.loads((run / "manifest.json").read_text())["site"]["config"]
    poly = boundary.polygon(stats.boundary_enu(cfg))
    ok = (f["status"] == "ok").to_numpy()
    expected = {}
    for lab in labels:
        bounds = []
        for s in summary["scenarios"]:
            e, n = f[f"landing_{s}_east_m"].to_numpy(), f[f"landing_{s}_north_m"].to_numpy()
            mine = member == lab
            landed = mine & ok & (f[f"landing_{s}_status"] == "ok").to_numpy() & np.isfinite(e)
            outside = int((~boundary.contains(poly, e[landed], n[landed])).sum())
            missing = int(mine.sum() - landed.sum())
            bounds.append(stats.clopper_pearson_upper(outside + missing, int(mine.sum())))
        expected[lab] = ("GO" if max(bounds) <= max_outside else "NO-GO", max(bounds))
    assert {v[0] for v in expected.values()} == {"GO", "NO-GO"}  # the boundary splits them
    text = report.write_report(run, summary, max_outside=max_outside, exports=False).read_text()
    for lab, (word, upper) in expected.items():
        row = re.search(r"<tr><td class='l'>" + re.escape(lab) + r"( \(nominal\))?</td>.*?</tr>", text).group(0)
        cell = re.findall(r"<td[^>]*>(.*?)</td>", row)[-1]
        assert cell.startswith(f"{word} ({upper:.1e}"), (lab, cell)
    go = sum(1 for w, _ in expected.values() if w == "GO")
    assert f"Each time step on its own rockets: {go} of 4 GO against {max_outside:.1e}" in _verdict_box(text)
    assert "Each bound holds for its time step alone" in text
    # files or ensemble members are no hours to choose between: no such column
    other = {**summary, "wind_members": {**summary["wind_members"], "kind": "number"}}
    assert "this time step alone" not in report.write_report(run, other, exports=False).read_text()


def test_wind_time_picks_the_nominal_member_and_the_report_says_so(members_run):
    """End to end: --wind-time with --wind-members flies the named hour as the nominal flight
    (runner.load_inputs through members.nominal), and the report names it and what chose it.
    conftest's session run: Calisto at Ponte de Sor (a range 0.1 deg around the pad), the four
    hourly steps 08:00-11:00Z as members, ``--wind-time 2023-10-13T10:00Z``, 24 rockets."""
    run = members_run
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["wind"]["members"]["nominal"] == "2023-10-13T10:00:00Z"
    assert manifest["wind"]["weather"]["time"] == "2023-10-13T10:00:00Z"  # the nominal flight's
    text = (run / "report.html").read_text()
    box = _verdict_box(text)
    assert "Across the 4 hourly time steps from 2023-10-13T08:00:00Z to 2023-10-13T11:00:00Z: a span of 3 h." in box
    assert ("Nominal flight: <b>2023-10-13T10:00:00Z</b>, chosen by <code>--wind-time</code> "
            "2023-10-13T10:00:00Z.") in box
    assert "<td class='l'>2023-10-13T10:00:00Z (nominal)</td>" in text
    assert "Each time step on its own rockets: 0 of 4 GO" in box  # 6 rockets each: too few
