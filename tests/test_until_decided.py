"""``run --until-decided`` (issue 11): stop once go / no-go is settled by the anytime-valid
confidence sequence (dispersion/sequential.py), in chunk order, so that where it stops does not
depend on --jobs; the run, summary, verdict and report say how many rockets and why."""

import json

import pandas as pd
import pytest

from dispersion import cli, config, stats

from conftest_post import frame

OLD_BOUNDARY = "boundary_deg = [[38.46, 33.62], [38.46, 33.80], [38.33, 33.80], [38.33, 33.62]]"


def site(tmp_path, boundary=None, name="site.toml"):
    """The default site, with another boundary (or none: boundary=False)."""
    text = config.default_site_path().read_text()
    assert OLD_BOUNDARY in text
    if boundary is False:
        lines = text.replace(OLD_BOUNDARY, "").splitlines()
        text = "\n".join(line for line in lines if not line.startswith("[range]")) + "\n"
    elif boundary is not None:
        text = text.replace(OLD_BOUNDARY, f"boundary_deg = {json.dumps(boundary)}")
    path = tmp_path / name
    path.write_text(text)
    return path


def run(tmp_path, run_id, *args):
    code = cli.main(["run", str(config.default_rocket_path()), *map(str, args), "--out",
                     str(tmp_path), "--run-id", run_id, "--no-report", "--seed", "17"])
    return code, tmp_path / run_id


@pytest.mark.slow
def test_a_clear_go_stops_early_and_equals_a_fixed_run_of_that_size(tmp_path, capsys):
    """With P(outside) = 0 and a 1e-2 threshold the sequence settles GO after a few hundred
    rockets; the run keeps exactly the chunks up to the deciding one, which are those of a
    plain run of that many rockets with the same seed and chunk size."""
    code, rd = run(tmp_path, "ud", site(tmp_path), "-n", "4000", "--chunk-size", "200",
                   "--until-decided", "--max-outside", "1e-2")
    err = capsys.readouterr().err
    assert code == 0
    m = json.loads((rd / "manifest.json").read_text())
    rule = m["until_decided"]
    n = m["samples"]
    assert rule["decision"] == "go" and rule["rockets"] == n and rule["max_rockets"] == 4000
    assert 200 <= n < 4000 and n % 200 == 0 and len(m["chunks"]) == n // 200
    assert sorted(p.name for p in (rd / "samples").glob("part-*")) == [
        f"part-{k:05d}.parquet" for k in range(n // 200)]
    assert f"settled GO after {n:,} rockets" in err
    # the first prefix that settles it: one chunk less does not
    from dispersion import sequential

    assert sequential.decide([0, 0, 0], [n] * 3, 1e-2) == "go"
    assert sequential.decide([0, 0, 0], [n - 200] * 3, 1e-2) is None
    summary = stats.read_summary(rd)
    assert summary["until_decided"]["decision"] == "go" and summary["samples"] == n
    assert "anytime-valid" in " ".join(stats.check(rd, 1e-2)[1])
    assert stats.check(rd, 1e-2)[0] == 0
    code, fixed = run(tmp_path, "fixed", site(tmp_path, name="s2.toml"), "-n", str(n),
                      "--chunk-size", "200")
    assert code == 0
    pd.testing.assert_frame_equal(frame(rd), frame(fixed))
    from dispersion import report

    html = report.write_report(rd, exports=False).read_text()
    assert "Stopping rule" in html and f"settled GO after {n:,} rockets" in html


def test_a_clear_no_go_stops_after_the_first_chunk(tmp_path):
    """A range a few hundred metres across around the pad: most landings are outside, and the
    first chunk already settles NO-GO."""
    tiny = [[38.401, 33.708], [38.401, 33.714], [38.395, 33.714], [38.395, 33.708]]
    code, rd = run(tmp_path, "tiny", site(tmp_path, tiny), "-n", "2000", "--chunk-size",
                   "100", "--until-decided")
    assert code == 0  # run exits 0 whatever the verdict; check gives the code
    m = json.loads((rd / "manifest.json").read_text())
    assert m["until_decided"]["decision"] == "no-go" and m["samples"] == 100
    assert stats.check(rd)[0] == 3


def test_not_settled_at_n_is_no_go(tmp_path):
    """Too few rockets to show P(outside) < 1e-3 even with none outside: not settled, and the
    verdict, on the anytime-valid bound, is NO-GO."""
    code, rd = run(tmp_path, "short", site(tmp_path), "-n", "400", "--chunk-size", "200",
                   "--until-decided")
    assert code == 0
    m = json.loads((rd / "manifest.json").read_text())
    assert m["until_decided"]["decision"] is None and m["samples"] == 400
    assert "not settled" in m["until_decided"]["stopped"]
    code, lines = stats.check(rd)
    assert code == 3 and "anytime-valid upper bound" in lines[0]


def test_until_decided_needs_a_boundary(tmp_path, capsys):
    code, rd = run(tmp_path, "nob", site(tmp_path, False), "-n", "400", "--until-decided")
    assert code == 2 and not rd.exists()
    assert "--until-decided needs a range boundary" in capsys.readouterr().err


@pytest.mark.slow
def test_judging_chunks_fly_in_batches_fixed_by_their_indices(tmp_path):
    """Issue 22, item 2: the chunks fly 1, 2, 4 ... to an engine batch (at most
    flight.MAX_BATCH rockets), the groups fixed by the chunks' indices, so a run's parts are
    the same with --jobs 1 and --jobs 2 (the waves differ, the batches do not): equal bit for bit (the parts' bytes differ only
    by the run id in their metadata)."""
    from dispersion import flight, runner

    chunks = [{"index": k} for k in range(20)]
    sizes = [len(g) for g in runner.decision_groups(chunks, 1000)]
    assert sizes == [1, 2, 4, 8, 5] and flight.MAX_BATCH // 1000 == 8
    assert [[c["index"] for c in g] for g in runner.decision_groups(chunks[::-1], 4096)][:3] == [
        [0], [1, 2], [3, 4]]
    args = ("-n", "1400", "--chunk-size", "200", "--until-decided", "--max-outside", "1e-2")
    _, one = run(tmp_path, "j1", site(tmp_path), *args)
    _, two = run(tmp_path, "j2", site(tmp_path, name="s2.toml"), *args, "--jobs", "2")
    m1, m2 = (json.loads((d / "manifest.json").read_text()) for d in (one, two))
    assert m1["until_decided"]["rockets"] == m2["until_decided"]["rockets"] >= 600
    pd.testing.assert_frame_equal(frame(one), frame(two), check_exact=True)
