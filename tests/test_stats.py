"""Run statistics (dispersion.stats) on synthetic run directories."""

import json
import math

import numpy as np
import pytest
from scipy import stats as sps

from dispersion import rundir, stats

from conftest_post import gaussian_cloud, make_run

P = (0.5, 0.9, 0.95, 0.99)


def strict_json(path):
    def bad(x):
        raise ValueError(f"non-strict JSON constant {x}")

    return json.loads(path.read_text(), parse_constant=bad)


@pytest.fixture(scope="module")
def gaussian_run(tmp_path_factory):
    n = 20000
    rng = np.random.default_rng(20260915)
    e, nn = gaussian_cloud(rng, n, 300.0, 100.0, 30.0, center=(1200.0, -800.0))
    run = make_run(tmp_path_factory.mktemp("gauss"), n=n, landings={"main": (e, nn)}, chunk_size=6000)
    return run, stats.write_summary(run), (e, nn)


def test_gaussian_axes_and_orientation_match_theory(gaussian_run):
    # Sampling error of a sample std is 1/sqrt(2N) = 0.5 % at N = 20000; the p = 0.99 quantile of
    # the Mahalanobis radius adds < 0.8 % (1-sigma). 3 % is > 3 sigma of both together. The major
    # axis azimuth has a standard error of s1 s2 / (sqrt(N) (s1^2 - s2^2)) = 0.15 deg: 1 deg is ~6 sigma.
    _, summary, _ = gaussian_run
    blk = summary["landing"]["main"]
    assert blk["n"] == 20000
    assert blk["center_east_m"] == pytest.approx(1200.0, abs=4 * 300 / math.sqrt(20000))
    assert blk["center_north_m"] == pytest.approx(-800.0, abs=4 * 300 / math.sqrt(20000))
    for ell in blk["ellipses"]:
        r = math.sqrt(sps.chi2.ppf(ell["p"], 2))
        assert ell["semi_major_m"] == pytest.approx(300.0 * r, rel=0.03)
        assert ell["semi_minor_m"] == pytest.approx(100.0 * r, rel=0.03)
        assert ell["orientation_deg"] == pytest.approx(30.0, abs=1.0)
    t3 = blk["three_sigma"]
    assert t3["semi_major_m"] == pytest.approx(900.0, rel=0.03)
    assert t3["semi_minor_m"] == pytest.approx(300.0, rel=0.03)
    assert t3["orientation_deg"] == pytest.approx(30.0, abs=1.0)


def test_containment_is_exact(gaussian_run):
    _, summary, _ = gaussian_run
    ells = summary["landing"]["main"]["ellipses"]
    assert [e["p"] for e in ells] == list(P)
    for e in ells:
        assert abs(e["containment"] - e["p"]) <= 1 / 20000


def test_containment_recounted_independently(gaussian_run):
    # Recount points inside each reported ellipse from its axes alone.
    _, summary, (e, n) = gaussian_run
    for ell in summary["landing"]["main"]["ellipses"]:
        th = math.radians(ell["orientation_deg"])
        de, dn = e - ell["center_east_m"], n - ell["center_north_m"]
        a = de * math.sin(th) + dn * math.cos(th)
        b = de * math.cos(th) - dn * math.sin(th)
        inside = (a / ell["semi_major_m"]) ** 2 + (b / ell["semi_minor_m"]) ** 2 <= 1 + 1e-9
        assert abs(inside.mean() - ell["p"]) <= 2 / 20000


def test_three_sigma_holds_98_9_percent_of_gaussian(gaussian_run):
    # 1 - exp(-9/2) = 0.98889; binomial sd at N = 20000 is 0.0007, so 0.004 is > 5 sigma.
    _, summary, _ = gaussian_run
    assert summary["landing"]["main"]["three_sigma"]["containment"] == pytest.approx(
        1 - math.exp(-4.5), abs=0.004
    )


def test_streamed_moments_equal_in_memory(gaussian_run):
    _, summary, (e, n) = gaussian_run
    blk = summary["landing"]["main"]
    np.testing.assert_allclose(blk["covariance_m2"], np.cov(e, n), rtol=1e-10)
    assert blk["center_east_m"] == pytest.approx(e.mean(), rel=1e-12)


def test_summary_json_is_strict_and_shaped(gaussian_run):
    run, summary, _ = gaussian_run
    on_disk = strict_json(run / "summary.json")
    assert on_disk == json.loads(json.dumps(summary))
    for key in ("run_id", "samples", "status_counts", "apogee_altitude_m", "landing"):
        assert key in on_disk
    assert set(on_disk["apogee_altitude_m"]) >= {"mean", "std", "min", "p01", "p05", "p50", "p95", "p99", "max"}
    assert set(on_disk["landing"]) == {"main", "drogue", "ballistic"}
    main = on_disk["landing"]["main"]
    assert set(main["ellipses"][0]) >= {
        "p", "center_east_m", "center_north_m", "semi_major_m", "semi_minor_m", "orientation_deg", "containment"
    }
    assert set(main["three_sigma"]) >= {"semi_major_m", "semi_minor_m", "orientation_deg", "containment"}
    assert set(main["distance_from_pad_m"]) >= {"p50", "p95", "p99", "max"}
    assert set(main["outside_range"]) >= {"count", "probability", "upper_95"}
    assert on_disk["apogee_position"]["ellipses"] and on_disk["main_deploy"]["ellipses"]
    assert not list(run.glob(".summary.json*"))  # atomic write leaves no temp file


def test_apogee_statistics(tmp_path):
    run = make_run(tmp_path, n=3001, seed=3)
    import pyarrow.dataset as ds

    a = ds.dataset(run / "samples", format="parquet").to_table(columns=["apogee_altitude_m"])
    a = a.column(0).to_numpy()
    s = stats.summarize(run)["apogee_altitude_m"]
    assert s["mean"] == pytest.approx(a.mean())
    assert s["std"] == pytest.approx(a.std(ddof=1))
    assert s["p01"] == pytest.approx(np.percentile(a, 1))
    assert s["p99"] == pytest.approx(np.percentile(a, 99))
    assert s["min"] == a.min() and s["max"] == a.max()


def test_ring_cloud_containment_holds(tmp_path):
    # Non-Gaussian: a ring of radius 1 km. The chi-square radius would be wrong here; the
    # empirical quantile still puts exactly the fraction p inside.
    n = 5000
    rng = np.random.default_rng(7)
    ang = rng.uniform(0, 2 * np.pi, n)
    rad = 1000.0 + 30.0 * rng.standard_normal(n)
    run = make_run(tmp_path, n=n, landings={"main": (rad * np.sin(ang), rad * np.cos(ang))})
    blk = stats.summarize(run)["landing"]["main"]
    for e in blk["ellipses"]:
        assert abs(e["containment"] - e["p"]) <= 1 / n
    # a ring's 50 % ellipse is nearly its radius (chi-square would give 1000/sqrt(2)*1.18 = 833 m)
    assert blk["ellipses"][0]["semi_major_m"] == pytest.approx(1000.0, rel=0.05)


def binomial_cdf(k, n, p):
    """P(X <= k) for X ~ Binomial(n, p), 0 < p < 1: the sum of the k + 1 terms
    C(n, i) p^i (1 - p)^(n - i), each in log space (exact integer C(n, i) from math.comb, so
    n = 1e5 does not overflow), with no special function in sight."""
    lp, lq = math.log(p), math.log1p(-p)
    logs = [math.log(math.comb(n, i)) + i * lp + (n - i) * lq for i in range(k + 1)]
    top = max(logs)
    return math.exp(top) * math.fsum(math.exp(x - top) for x in logs)


def cp_upper_by_bisection(k, n, confidence=0.95):
    """The one-sided Clopper-Pearson upper bound from its definition: the p at which
    P(X <= k) = 1 - confidence, found by bisection (P(X <= k) falls as p grows) down to adjacent
    floats. Independent of scipy's beta distribution, which the code under test uses."""
    alpha = 1.0 - confidence
    lo, hi = 0.0, 1.0
    while True:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            return mid
        if binomial_cdf(k, n, mid) > alpha:
            lo = mid
        else:
            hi = mid


# Rounding in the log-space sums (~1e-13 relative) moves the bisection's root by less than this.
RTOL_BISECTION = 1e-11


@pytest.mark.parametrize("n", [1, 2, 20, 1000, 2995, 10000, 100000])
def test_clopper_pearson_closed_forms(n):
    # k = 0: P(X <= 0) = (1 - p)^n = alpha, so p = 1 - alpha^(1/n) (the "rule of three" ~ 3/n),
    # written with expm1: 1 - 0.05 ** (1 / n) itself loses digits to cancellation at large n.
    assert stats.clopper_pearson_upper(0, n) == pytest.approx(-math.expm1(math.log(0.05) / n),
                                                              rel=1e-12)
    # k = n - 1: P(X <= n - 1) = 1 - p^n = alpha, so p = (1 - alpha)^(1/n).
    assert stats.clopper_pearson_upper(n - 1, n) == pytest.approx(0.95 ** (1 / n), rel=1e-12)
    assert stats.clopper_pearson_upper(n, n) == 1.0  # nothing can be ruled out


@pytest.mark.parametrize("k, n", [(1, 10), (3, 20), (1, 10000), (10, 5000), (30, 1000),
                                  (50, 10000), (5, 100000)])
def test_clopper_pearson_solves_its_defining_equation(k, n):
    expected = cp_upper_by_bisection(k, n)
    assert stats.clopper_pearson_upper(k, n) == pytest.approx(expected, rel=RTOL_BISECTION)


def test_clopper_pearson_published_values():
    # GenBinomApps (CRAN), example of clopper.pearson.ci(5, 100000, alpha = 0.05), one-sided
    # upper: "Upper.limit = 0.0001051275"; to half a unit in its last printed digit.
    assert stats.clopper_pearson_upper(5, 100000) == pytest.approx(0.0001051275, abs=5e-11)
    # R, binom.test(4, 20): "95 percent confidence interval: 0.057334 0.436614". The upper end
    # of a two-sided 95 % Clopper-Pearson interval is the one-sided 97.5 % bound.
    assert stats.clopper_pearson_upper(4, 20, confidence=0.975) == pytest.approx(0.436614,
                                                                                  abs=5e-7)
    # and the bisection reproduces both, so it can stand in for a table elsewhere
    assert cp_upper_by_bisection(5, 100000) == pytest.approx(0.0001051275, abs=5e-11)
    assert cp_upper_by_bisection(4, 20, confidence=0.975) == pytest.approx(0.436614, abs=5e-7)


def test_clopper_pearson_edges():
    assert stats.clopper_pearson_upper(0, 10000) == pytest.approx(3.0 / 10000, rel=0.01)  # rule of three
    assert stats.clopper_pearson_upper(0, 1) == pytest.approx(0.95)
    assert stats.clopper_pearson_upper(5, 5) == 1.0
    assert stats.clopper_pearson_upper(0, 0) == 1.0


def test_outside_range_counts_and_bound(tmp_path):
    # 30 of 1000 landings 20 km east: outside the ~8 km Aksaray box; the rest at the pad.
    n = 1000
    e = np.zeros(n)
    e[:30] = 20_000.0
    run = make_run(tmp_path, n=n, landings={"main": (e, np.zeros(n))})
    out = stats.summarize(run)["landing"]["main"]["outside_range"]
    assert out["count"] == 30 and out["n"] == n
    assert out["probability"] == pytest.approx(0.03)
    assert out["upper_95"] == pytest.approx(cp_upper_by_bisection(30, 1000), rel=RTOL_BISECTION)


def test_point_in_polygon():
    sq_x, sq_y = [0, 10, 10, 0], [0, 0, 10, 10]
    x = np.array([5, 15, -1, 5, 9.99, np.nan])
    y = np.array([5, 5, 5, 11, 0.01, 5])
    np.testing.assert_array_equal(stats.points_in_polygon(x, y, sq_x, sq_y), [1, 0, 0, 0, 1, 0])
    # concave "C": the notch is outside
    cx = [0, 10, 10, 3, 3, 10, 10, 0]
    cy = [0, 0, 3, 3, 7, 7, 10, 10]
    got = stats.points_in_polygon(np.array([1.0, 6.0, 6.0, 6.0]), np.array([5.0, 5.0, 1.0, 9.0]), cx, cy)
    np.testing.assert_array_equal(got, [1, 0, 1, 1])
    # winding direction and a repeated closing vertex do not matter
    got2 = stats.points_in_polygon(x, y, sq_x[::-1] + [sq_x[-1]], sq_y[::-1] + [sq_y[-1]])
    np.testing.assert_array_equal(got2, [1, 0, 0, 0, 1, 0])


def test_boundary_enu_of_aksaray_box():
    from conftest_post import AKSARAY_BOUNDARY, PAD

    e, n = stats.boundary_enu(dict(PAD, boundary_deg=AKSARAY_BOUNDARY))
    # 38.46 N is 0.062 deg = 6.9 km north of the pad; 33.80 E is 0.089 deg = 7.8 km east
    assert n[0] == pytest.approx(6.88e3, rel=0.01)
    assert e[1] == pytest.approx(7.76e3, rel=0.01)
    assert stats.boundary_enu(dict(PAD, boundary_deg=None)) is None


def test_single_rocket(tmp_path):
    run = make_run(tmp_path, n=1, constant=True)
    s = stats.write_summary(run)
    strict_json(run / "summary.json")
    assert s["apogee_altitude_m"]["std"] is None
    for sc in ("main", "drogue", "ballistic"):
        blk = s["landing"][sc]
        assert blk["n"] == 1
        for e in blk["ellipses"]:
            assert e["semi_major_m"] == 0 and e["semi_minor_m"] == 0 and e["containment"] == 1.0
        assert blk["three_sigma"]["containment"] == 1.0


def test_no_uncertainty_all_identical(tmp_path):
    run = make_run(tmp_path, n=50, constant=True, inputs=())
    s = stats.summarize(run)
    for sc in ("main", "drogue", "ballistic"):
        blk = s["landing"][sc]
        assert blk["n"] == 50
        assert all(e["semi_major_m"] < 1e-6 and e["containment"] == 1.0 for e in blk["ellipses"])
        assert blk["three_sigma"]["semi_major_m"] < 1e-6
        assert blk["three_sigma"]["containment"] == 1.0
        d = blk["distance_from_pad_m"]
        assert d["p50"] == pytest.approx(d["max"])
    assert s["apogee_altitude_m"]["std"] == pytest.approx(0.0, abs=1e-9)


def test_constant_input_gives_null_rho(tmp_path):
    run = make_run(tmp_path, n=200, constant=True)
    s = stats.write_summary(run)
    strict_json(run / "summary.json")
    assert all(v is None for v in s["sensitivity"]["rho"]["apogee_altitude_m"].values())


def test_spearman_matches_scipy(tmp_path):
    run = make_run(tmp_path, n=500, seed=11)
    s = stats.summarize(run)
    import pyarrow.dataset as ds

    t = ds.dataset(run / "samples", format="parquet").to_table().to_pandas()
    rho = s["sensitivity"]["rho"]
    for inp in ("thrust_scale", "wind_speed_scale"):
        exp = sps.spearmanr(t[inp], t["apogee_altitude_m"]).statistic
        assert rho["apogee_altitude_m"][inp] == pytest.approx(exp, abs=1e-12)
        dist = np.hypot(t["landing_main_east_m"], t["landing_main_north_m"])
        assert rho["landing_main_distance_m"][inp] == pytest.approx(sps.spearmanr(t[inp], dist).statistic, abs=1e-12)
    assert abs(rho["apogee_altitude_m"]["thrust_scale"]) > 0.9


def test_collinear_cloud(tmp_path):
    # Points on a line at azimuth atan2(1, 2) = 26.565 deg: singular covariance, zero minor axis.
    n = 1000
    t = np.random.default_rng(5).standard_normal(n) * 200.0
    run = make_run(tmp_path, n=n, landings={"main": (t, 2.0 * t)})
    blk = stats.summarize(run)["landing"]["main"]
    for e in blk["ellipses"]:
        assert e["semi_minor_m"] == 0.0
        assert e["semi_major_m"] > 0
        assert e["orientation_deg"] == pytest.approx(math.degrees(math.atan2(1, 2)), abs=1e-6)
        assert abs(e["containment"] - e["p"]) <= 1 / n
    assert blk["three_sigma"]["semi_major_m"] == pytest.approx(3 * 200 * math.sqrt(5), rel=0.1)


def test_north_south_line_orientation_in_range(tmp_path):
    n = 100
    t = np.linspace(-500, 500, n)
    run = make_run(tmp_path, n=n, landings={"main": (np.zeros(n), t), "drogue": (t, np.zeros(n))})
    s = stats.summarize(run)["landing"]
    assert s["main"]["three_sigma"]["orientation_deg"] == pytest.approx(0.0, abs=1e-9)
    assert s["drogue"]["three_sigma"]["orientation_deg"] == pytest.approx(90.0)
    for sc in ("main", "drogue"):
        assert 0.0 <= s[sc]["three_sigma"]["orientation_deg"] < 180.0


def test_no_ok_rockets(tmp_path):
    n = 20
    run = make_run(tmp_path, n=n, status=["nonfinite"] * 15 + ["no_liftoff"] * 5)
    s = stats.write_summary(run)
    strict_json(run / "summary.json")
    assert s["status_counts"] == {"nonfinite": 15, "no_liftoff": 5}
    for sc in ("main", "drogue", "ballistic"):
        blk = s["landing"][sc]
        assert blk["n"] == 0 and blk["ellipses"] == [] and blk["three_sigma"] is None
        assert blk["outside_range"] is None
    assert s["apogee_altitude_m"]["mean"] is None
    code, lines = stats.check(run)
    assert code == 3
    assert "no ok landing" in lines[0]


def test_one_parachute_run(tmp_path):
    run = make_run(tmp_path, n=300, scenarios=("main", "ballistic"))
    s = stats.write_summary(run)
    strict_json(run / "summary.json")
    assert s["scenarios"] == ["main", "ballistic"]
    d = s["landing"]["drogue"]
    assert d["n"] == 0 and d["ellipses"] == [] and d["available"] is False
    assert s["landing"]["main"]["n"] == 300 and s["landing"]["ballistic"]["n"] == 300
    assert "landing_drogue_distance_m" not in s["sensitivity"]["rho"]
    code, lines = stats.check(run, max_outside=0.05)
    assert code == 0, lines  # drogue is not a scenario of this rocket: not a no-go
    assert "drogue" not in stats.format_summary(s)  # not a scenario of this rocket: not listed


def test_status_counts_and_mixed_failures(tmp_path):
    st = ["ok"] * 90 + ["max_time"] * 6 + ["nonfinite"] * 4
    run = make_run(tmp_path, n=100, status=st)
    s = stats.summarize(run)
    assert s["status_counts"] == {"ok": 90, "max_time": 6, "nonfinite": 4}
    assert s["landing"]["main"]["n"] == 90
    assert any("left out of the statistics and counted as landing outside" in note
               for note in s["notes"])
    code, lines = stats.check(run)
    assert any(line.startswith("warning") for line in lines)


def test_check_exit_codes(tmp_path):
    go = make_run(tmp_path, n=4000, run_id="go")
    assert stats.check(go)[0] == 0  # 0 of 4000 outside: upper bound 7.5e-4 <= 1e-3
    # a threshold that 0 of 4000 cannot demonstrate: no-go on every scenario
    code, lines = stats.check(go, max_outside=1e-4)
    assert code == 3 and len(lines) == 3 and all(line.startswith("NO-GO") for line in lines)
    nob = make_run(tmp_path, n=50, boundary=None, run_id="nob")
    code, lines = stats.check(nob)
    assert code == 2 and "no range boundary" in lines[0]
    n = 1000
    e = np.zeros(n)
    e[:5] = 50_000.0
    bad = make_run(tmp_path, n=n, landings={"ballistic": (e, np.zeros(n))}, run_id="bad")
    code, lines = stats.check(bad, max_outside=0.005)  # 0/1000: 3.0e-3 go; 5/1000: 1.05e-2 no-go
    assert code == 3 and len(lines) == 1 and "ballistic" in lines[0]


def test_check_uses_summary_json(tmp_path):
    run = make_run(tmp_path, n=400)
    s = stats.write_summary(run)
    s["landing"]["main"]["outside_range"]["upper_95"] = 0.5  # stale file wins over the dataset
    (run / "summary.json").write_text(json.dumps(s))
    code, lines = stats.check(run, max_outside=0.1)
    assert code == 3 and "main" in lines[0]


def test_format_summary_mentions_key_numbers(gaussian_run):
    _, summary, _ = gaussian_run
    text = stats.format_summary(summary)
    assert "N = 20000" in text and "p95 ellipse" in text and "3-sigma" in text
    assert "upper" in text and "p99" in text


def test_ellipse_outline_is_closed_and_counterclockwise():
    e, n = stats.ellipse_outline(10.0, 20.0, 300.0, 100.0, 30.0, n=72)
    assert e.shape == (73,) and e[0] == e[-1] and n[0] == n[-1]
    area = 0.5 * np.sum(e[:-1] * n[1:] - e[1:] * n[:-1])
    assert area == pytest.approx(math.pi * 300 * 100, rel=2e-3)  # positive: counterclockwise
    # first vertex on the major axis, at azimuth 30 deg from the centre
    assert math.degrees(math.atan2(e[0] - 10.0, n[0] - 20.0)) == pytest.approx(30.0)


def test_empty_run_directory(tmp_path):
    (tmp_path / "samples").mkdir()
    s = stats.summarize(tmp_path)
    assert s["rows"] == 0 and s["landing"]["main"]["n"] == 0
    json.dumps(s, allow_nan=False)


def test_result_independent_of_batching(tmp_path, monkeypatch):
    # Many small batches (the out-of-memory path) give the same numbers as one batch per file.
    run = make_run(tmp_path, n=5000, seed=9, chunk_size=1700)
    ref = stats.summarize(run)
    monkeypatch.setattr(rundir, "BATCH_ROWS", 333)
    small = stats.summarize(run)
    a, b = ref["landing"]["main"], small["landing"]["main"]
    np.testing.assert_allclose(a["covariance_m2"], b["covariance_m2"], rtol=1e-10)
    for ea, eb in zip(a["ellipses"], b["ellipses"]):
        assert ea["semi_major_m"] == pytest.approx(eb["semi_major_m"], rel=1e-10)
        assert ea["containment"] == eb["containment"]
    assert ref["apogee_altitude_m"] == small["apogee_altitude_m"]
    assert ref["sensitivity"] == small["sensitivity"]


def test_no_go_hint_when_run_too_small(tmp_path):
    run = make_run(tmp_path, n=2000)
    code, lines = stats.check(run, max_outside=1e-3)
    # zero outside gives the bound 1 - 0.05^(1/N) <= 1e-3 once N >= ln 0.05 / ln(1 - 1e-3) = 2994.2
    assert math.ceil(math.log(0.05) / math.log1p(-1e-3)) == 2995
    assert code == 3 and "N >= 2995" in lines[0]


def _one_scenario_summary(rows, samples, n_ok, count):
    return {"run_id": "r", "range": {"boundary": True}, "samples": samples, "rows": rows,
            "scenarios": ["main"],
            "landing": {"main": {"n": n_ok, "outside_range": {
                "count": count, "n": n_ok, "probability": count / n_ok,
                "upper_95": cp_upper_by_bisection(count, n_ok)}}}}


def test_verdict_counts_rockets_without_a_landing_as_outside():
    from dispersion import stats as st

    # all ok: the run's own bound decides
    code, lines = st.verdict(_one_scenario_summary(5000, 5000, 5000, 0), 1e-3)
    assert code == 0
    # 10 rockets never landed: they count as outside, which turns the verdict
    code, lines = st.verdict(_one_scenario_summary(5000, 5000, 4990, 0), 1e-3)
    assert code == 3
    assert "counting the 10 rockets without a landing as outside" in lines[0]
    assert f"{cp_upper_by_bisection(10, 5000):.2e}" in lines[0]  # 3.39e-03


def test_verdict_of_an_incomplete_run_is_no_go():
    from dispersion import stats as st

    code, lines = st.verdict(_one_scenario_summary(3000, 5000, 3000, 0), 0.5)
    assert code == 3
    assert lines[0].startswith("NO-GO run incomplete: 3000 of 5000 rockets flown")


def test_each_scenario_is_counted_over_its_own_ok_descents(tmp_path):
    """SPEC 3.4: a scenario's landing statistics are over the rockets whose landing_S_status
    is ok. 100 of 2000 ballistic descents failed (nonfinite): ballistic counts 1900 landings and
    says why, and main and drogue keep all 2000."""
    n = 2000
    ballistic = np.array(["ok"] * n, dtype=object)
    ballistic[::20] = "nonfinite"
    run = make_run(tmp_path, n=n, landing_status={"ballistic": ballistic})
    summary = stats.summarize(run)
    assert summary["status_counts"] == {"ok": n}
    land = summary["landing"]
    assert land["ballistic"]["n"] == n - 100
    assert land["ballistic"]["status_counts"] == {"ok": n - 100, "nonfinite": 100}
    assert land["main"]["n"] == land["drogue"]["n"] == n
    assert land["main"]["status_counts"] == {"ok": n}
    # check counts the 100 rockets without a ballistic landing as outside
    code, lines = stats.verdict(summary, 0.5)
    assert any("counting the 100 rockets without a landing as outside" in line
               for line in lines), lines


def without_zones(summary):
    """A copy of the summary as written before the zones (no ``zones`` keys); the export and
    report tests use it too."""
    out = json.loads(json.dumps(summary))
    for blk in out["landing"].values():
        for key in ("zones", "zones_unavailable", "zones_method"):
            blk.pop(key, None)
    return out


def without_zone(summary, s, p, legacy=False):
    """A copy of the summary where scenario s has no zone at p: moved to ``zones_unavailable``
    with a note, or (``legacy``) kept in ``zones`` marked ``available`` False."""
    out = json.loads(json.dumps(summary))
    blk = out["landing"][s]
    z = next(z for z in blk["zones"] if z["p"] == p)
    note = {"p": p, "confidence": 0.95, "note": "too few landings (test)"}
    if legacy:
        blk["zones"][blk["zones"].index(z)] = dict(note, available=False)
    else:
        blk["zones"].remove(z)
        blk["zones_unavailable"] = blk.get("zones_unavailable", []) + [note]
    return out


def test_format_summary_compares_the_99_zone_with_the_99_ellipse(gaussian_run):
    _, summary, _ = gaussian_run
    blk = summary["landing"]["main"]
    z99 = next(z for z in blk["zones"] if z["p"] == 0.99)
    e99 = next(e for e in blk["ellipses"] if e["p"] == 0.99)
    ratio = z99["area_m2"] / (math.pi * e99["semi_major_m"] * e99["semi_minor_m"])
    lines = stats.format_summary(summary).splitlines()
    main = next(i for i, line in enumerate(lines) if line.startswith("main"))
    zl = lines[main + 1]  # the scenario's zone line follows its ellipse line
    assert zl.lstrip().startswith(f"99 % zone {z99['area_m2'] / 1e6:.3f} km^2 in "
                                  f"{z99['polygon_count']} polygon")
    assert f"{ratio:.2f} x the 99 % ellipse's" in zl and "95 % confidence" in zl
    assert 0.7 < ratio < 1.6  # a Gaussian cloud: about the ellipse's size
    assert sum("99 % zone" in line for line in lines) == len(summary["scenarios"])


def test_format_summary_without_zones_or_a_99_zone(gaussian_run, tmp_path):
    _, summary, _ = gaussian_run
    text = stats.format_summary(without_zones(summary))  # a summary written before the zones
    assert "zone" not in text and "p95 ellipse" in text
    for legacy in (False, True):
        text = stats.format_summary(without_zone(summary, "main", 0.99, legacy=legacy))
        assert "99 % zone: none (too few landings (test))" in text
    # a real run too small for the 99 % zone: its note, not a crash
    small = stats.summarize(make_run(tmp_path, n=400))
    assert any(z["p"] == 0.99 for z in small["landing"]["main"]["zones_unavailable"])
    text = stats.format_summary(small)
    assert text.count("99 % zone: none (too few landings for a zone holding 99%") == 3
