"""``python -m validate report``: the static site of a small real study, tested in a real
browser (Playwright driving Debian's Chromium, /usr/bin/chromium; skipped with the reason when
either is missing).

The study (module fixture): the planar hopper's soft Hermite-Simpson plan replayed open loop,
with PD and with TVLQR under ``mujoco`` and ``smooth``, plus a video of each TVLQR replay and a
``peers.json``; then the report through the command line. Every check compares the page with
the database, read independently of the report's code.
"""
from __future__ import annotations

import json
import math
import os
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from validate.report.scale import METRICS, colour, resolve
from validate.results_db import ResultsDB

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run", "--disable-quic"]
ROBOT = "planar_hopper"
VARIANTS = ["mujoco", "smooth"]
CONTROLLERS = ["open_loop", "pd", "tvlqr"]
VIDEO_CONTROLLER = "tvlqr"


def _report(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "validate", "report", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


# --------------------------------------------------------------------------- bad input (fast)
def _assert_bad_input(proc, out: Path):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in proc.stderr, proc.stderr
    assert not out.exists(), "bad input must write nothing"


def test_missing_study_folder_is_bad_input(tmp_path):
    out = tmp_path / "site"
    _assert_bad_input(_report(tmp_path / "nope", "--out", out), out)
    assert not (tmp_path / "nope").exists()


def test_folder_without_database_is_bad_input(tmp_path):
    (tmp_path / "study").mkdir()
    out = tmp_path / "site"
    _assert_bad_input(_report(tmp_path / "study", "--out", out), out)
    assert list((tmp_path / "study").iterdir()) == []


def test_corrupt_or_foreign_database_is_bad_input(tmp_path):
    study = tmp_path / "study"
    study.mkdir()
    (study / "results.sqlite").write_bytes(b"this is not SQLite" * 100)
    out = tmp_path / "site"
    _assert_bad_input(_report(study, "--out", out), out)
    (study / "results.sqlite").unlink()
    with sqlite3.connect(study / "results.sqlite") as con:
        con.execute("CREATE TABLE other (x)")
    _assert_bad_input(_report(study, "--out", out), out)


def test_unwritable_out_is_bad_input(tmp_path):
    ResultsDB(tmp_path / "study").close()  # an empty study database
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = _report(tmp_path / "study", "--out", blocker)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert blocker.read_text() == "x"


def test_empty_database_gives_a_page(tmp_path):
    ResultsDB(tmp_path / "study").close()
    proc = _report(tmp_path / "study", "--out", tmp_path / "site", "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "no solves" in Path(summary["index"]).read_text()


# --------------------------------------------------------------------------- the real study
@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A small real study with videos and peers.json, and its report built by the CLI."""
    out = tmp_path_factory.mktemp("study")
    cmd = [sys.executable, "-m", "validate", "study", "--robot", ROBOT, "--quick", "--sim-contacts",
           ",".join(VARIANTS), "--controllers", ",".join(CONTROLLERS), "--out", str(out), "--workers", "2",
           "--no-progress", "--json"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    from validate.study import write_videos

    videos = write_videos(out, ROBOT, VIDEO_CONTROLLER)
    (out / "peers.json").write_text(json.dumps([{"method": "report (2016)", "goal_error_m": 0.35},
                                                {"method": "this study, MPC", "goal_error_m": 0.002}]))
    site = out / "report"
    t0 = time.perf_counter()
    proc = _report(out, "--out", site, "--json")
    build_s = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    with ResultsDB.read_only(out) as db:
        replays, solves = db.rows("replays"), db.rows("solves")
    print(f"report: {summary['bytes'] / 1e6:.2f} MB, {summary['pages']} pages, built in {build_s:.1f} s")
    return {"out": out, "site": site, "summary": summary, "replays": replays, "solves": solves,
            "videos": videos, "build_s": build_s}


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install playwright)")
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


class Page:
    """A browser page that records console errors, page errors and failed requests."""

    def __init__(self, browser, width=1280, height=900):
        self.context = browser.new_context(viewport={"width": width, "height": height})
        self.page = self.context.new_page()
        self.errors = []
        self.page.on("console", lambda m: self.errors.append(f"console: {m.text}") if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.on("requestfailed", lambda r: self.errors.append(f"requestfailed: {r.url} {r.failure}"))

    def open(self, path: Path):
        self.page.goto(path.resolve().as_uri())
        self.page.wait_for_load_state("load")
        return self.page


@pytest.fixture
def page(browser):
    p = Page(browser)
    yield p
    p.context.close()


def _db_value(row: dict, key: str):
    return row.get(key) if key in row else row["metrics"].get(key)


def _same(page_raw: str, db) -> bool:
    if db is None:
        return page_raw == ""
    value = json.loads(page_raw) if not isinstance(db, str) else page_raw
    if isinstance(db, float):
        return math.isclose(float(value), db, rel_tol=0, abs_tol=0)
    return value == db


# --------------------------------------------------------------------------- browser tests

@pytest.mark.slow
def test_every_page_loads_images_decode_videos_play(study, page):
    site = study["site"]
    pages = [site / "index.html", *sorted((site / "cells").glob("*.html"))]
    assert len(pages) == study["summary"]["pages"] == 1 + len(study["replays"]) + len(VARIANTS)
    n_images = n_videos = 0
    for path in pages:
        pg = page.open(path)
        pg.wait_for_function("Array.from(document.images).every(i => i.complete)", timeout=20000)
        bad = pg.evaluate("Array.from(document.images).filter(i => !(i.naturalWidth > 0)).map(i => i.src)")
        assert bad == [], f"{path.name}: images that do not decode: {bad}"
        n_images += pg.evaluate("document.images.length")
        if pg.evaluate("document.querySelectorAll('video').length"):
            pg.wait_for_function("Array.from(document.querySelectorAll('video'))"
                                 ".every(v => v.readyState >= 1 && v.duration > 0)", timeout=20000)
            n_videos += pg.evaluate("document.querySelectorAll('video').length")
        assert page.errors == [], f"{path.name}: {page.errors}"
    # every replay page has its plan-vs-simulation figure and its contact-force figure
    assert n_images >= 2 * len(study["replays"])
    # the TVLQR videos: on their replay pages and on their plan × variant pages
    assert len(study["videos"]) == len(VARIANTS) and n_videos == 2 * len(VARIANTS)


@pytest.mark.slow
def test_heatmap_cells_equal_the_database_and_the_colour_scale(study, page):
    pg = page.open(study["site"] / "index.html")
    blob = json.loads(pg.eval_on_selector("#report-data", "e => e.textContent"))
    scales = next(r for r in blob["robots"] if r["robot"] == ROBOT)["scales"]
    db = {r["key"]: r for r in study["replays"]}
    horizon = max(r["metrics"]["t_end_s"] for r in study["replays"])
    for metric in METRICS:
        pg.select_option(f'select.metric-select[data-robot="{ROBOT}"]', metric)
        cells = pg.eval_on_selector_all(
            f"#heatmap-{ROBOT} rect.hm-cell",
            "rs => rs.map(r => [r.dataset.key, r.dataset.value, r.getAttribute('fill'), r.dataset.metric])")
        assert sorted(c[0] for c in cells) == sorted(db), metric  # one cell per replay, each once
        expected_scale = resolve(metric, [_db_value(r, metric) for r in db.values()], horizon)
        assert scales[metric] == expected_scale, metric
        for key, value, fill, shown in cells:
            want = _db_value(db[key], metric)
            assert shown == metric
            assert _same(value, want), (metric, key, value, want)
            assert fill == colour(want, expected_scale), (metric, key, fill, want)
        assert page.errors == []
    # the panels: one per controller, titled by it
    assert pg.eval_on_selector_all(".hm-panel figcaption", "fs => fs.map(f => f.textContent)") == CONTROLLERS


@pytest.mark.slow
def test_clicking_a_cell_opens_its_page_with_the_database_numbers(study, page):
    pg = page.open(study["site"] / "index.html")
    row = next(r for r in study["replays"] if r["controller"] == "tvlqr" and r["sim_contact"] == "smooth")
    solve = next(s for s in study["solves"] if s["key"] == row["solve_key"])
    with pg.expect_navigation():
        pg.click(f'#heatmap-{ROBOT} rect.hm-cell[data-key="{row["key"]}"]')
    assert pg.url.endswith(f"cells/{row['key']}.html")
    assert pg.get_attribute("h1", "data-key") == row["key"]
    assert "tvlqr" in pg.inner_text("h1") and "smooth" in pg.inner_text("h1")
    shown = dict(pg.eval_on_selector_all("td[data-metric]", "ts => ts.map(t => [t.dataset.metric, t.dataset.raw])"))
    for key in ("success", "final_goal_error_m", "base_rmse_m", "time_to_divergence_s",
                "interval_base_defect_rms_m", "max_penetration_m", "foot_slip_m", "stop_reason", "t_end_s"):
        assert _same(shown[key], _db_value(row, key)), (key, shown[key], _db_value(row, key))
    solve_shown = dict(pg.eval_on_selector_all("td[data-solve]", "ts => ts.map(t => [t.dataset.solve, t.dataset.raw])"))
    for key in ("solve_status", "iterations", "solve_time_s", "cost", "goal_error_m"):
        assert _same(solve_shown[key], _db_value(solve, key)), (key, solve_shown[key])
    # the versions it was produced with
    text = pg.inner_text("section.versions")
    assert row["inputs"]["code"] in text and solve["inputs"]["deps"]["mujoco"] in text
    assert page.errors == []


def _visible_rows(pg):
    return pg.eval_on_selector_all(
        "#cells-table tbody tr", "rs => rs.filter(r => !r.hidden && r.offsetParent !== null).map(r => r.dataset.key)")


def _column(pg, col):
    return pg.eval_on_selector_all(
        f'#cells-table tbody tr:not([hidden]) td[data-col="{col}"]', "ts => ts.map(t => t.dataset.value)")


@pytest.mark.slow
def test_table_filter_and_sort(study, page):
    pg = page.open(study["site"] / "index.html")
    replays = study["replays"]
    assert len(_visible_rows(pg)) == len(replays)
    pg.select_option('select[data-filter="controller"]', "pd")
    assert sorted(_visible_rows(pg)) == sorted(r["key"] for r in replays if r["controller"] == "pd")
    assert pg.inner_text("#cells-count") == f"{len(VARIANTS)} of {len(replays)} cells"
    pg.select_option('select[data-filter="controller"]', "")
    pg.fill("#cells-search", "smooth")
    assert sorted(_visible_rows(pg)) == sorted(r["key"] for r in replays if r["sim_contact"] == "smooth")
    pg.fill("#cells-search", "")
    succeeded = [r["key"] for r in replays if r["success"]]
    pg.select_option('select[data-filter="success"]', "1")
    assert sorted(_visible_rows(pg)) == sorted(succeeded)
    pg.select_option('select[data-filter="success"]', "")

    want = sorted(replays, key=lambda r: r["final_goal_error_m"])
    pg.click('#cells-table th[data-sort="final_goal_error_m"]')
    assert pg.get_attribute('#cells-table th[data-sort="final_goal_error_m"]', "aria-sort") == "ascending"
    assert _visible_rows(pg) == [r["key"] for r in want]
    values = [float(v) for v in _column(pg, "final_goal_error_m")]
    assert values == sorted(values)
    pg.click('#cells-table th[data-sort="final_goal_error_m"]')
    assert _visible_rows(pg) == [r["key"] for r in want[::-1]]
    # time to divergence: runs that never diverged (no value) sort last (ascending order)
    pg.click('#cells-table th[data-sort="time_to_divergence_s"]')
    ttd = _column(pg, "time_to_divergence_s")
    n_none = sum(1 for r in replays if r["time_to_divergence_s"] is None)
    assert ttd[len(ttd) - n_none:] == [""] * n_none
    finite = [float(v) for v in ttd[:len(ttd) - n_none]]
    assert finite == sorted(finite)
    # filter and sort together: the sorted order survives a filter
    order = _visible_rows(pg)
    pg.select_option('select[data-filter="variant"]', "mujoco")
    mujoco = {r["key"] for r in replays if r["sim_contact"] == "mujoco"}
    assert _visible_rows(pg) == [k for k in order if k in mujoco]
    assert page.errors == []


@pytest.mark.slow
def test_phone_width(study, browser):
    p = Page(browser, width=375, height=812)
    try:
        for path in (study["site"] / "index.html", study["site"] / "cells" / f"{study['replays'][0]['key']}.html"):
            pg = p.open(path)
            width = pg.evaluate("document.scrollingElement.scrollWidth")
            assert width <= 375 + 1, f"{path.name}: horizontal overflow, scrollWidth {width}"
        pg = p.open(study["site"] / "index.html")
        cell = pg.locator(f"#heatmap-{ROBOT} rect.hm-cell").first
        assert cell.is_visible()
        box = cell.bounding_box()
        assert box["width"] > 10 and box["x"] >= 0 and box["x"] + box["width"] <= 375
        assert pg.locator(f"#heatmap-{ROBOT} rect.hm-cell").count() == len(study["replays"])
        assert p.errors == []
    finally:
        p.context.close()


@pytest.mark.slow
def test_peers_and_solve_speed_sections(study, page):
    pg = page.open(study["site"] / "index.html")
    assert "report (2016)" in pg.inner_text("#peers")
    shown = dict(pg.eval_on_selector_all("table.solves [data-solve]", "ts => ts.map(t => [t.dataset.solve, t.dataset.raw])"))
    (solve,) = study["solves"]
    for key in ("iterations", "solve_time_s", "cost", "goal_error_m"):
        assert _same(shown[key], _db_value(solve, key)), key
    assert "No RL evaluations" in pg.inner_text("#rl")


# --------------------------------------------------------------------------- a synthetic database (fast)
def _synthetic(folder: Path) -> dict:
    """A database written by hand: two planar plans (soft and hard_noslip, Hermite-Simpson), an
    older superseded soft solve, a failed hard_coulomb solve, and replays whose values span
    the scales (tiny, huge, None, a failed replay). No artefacts: the pages say so."""
    values = [1e-4, 0.003, 0.02, 0.3, 2.5, None]
    with ResultsDB(folder) as db:
        db.put("solves", "old_soft", ROBOT, "ok", {"code": "old"}, {"contact": "soft", "scheme": "hermite_simpson",
                                                                     "solve_status": "Solve_Succeeded"})
        time.sleep(0.01)
        for key, contact, status in (("s_soft", "soft", "ok"), ("s_noslip", "hard_noslip", "ok"),
                                     ("s_coulomb", "hard_coulomb", "solve_failed")):
            db.put("solves", key, ROBOT, status, {"code": "new", "deps": {"mujoco": "4.0.1"}},
                   {"contact": contact, "scheme": "hermite_simpson", "iterations": 50, "solve_time_s": 1.25,
                    "cost": 3.5, "goal_error_m": 1e-4, "solve_status": "Solve_Succeeded" if status == "ok" else
                    "Maximum_Iterations_Exceeded", "success": status == "ok", "audit": {"checked": True}})
        db.put("replays", "r_old", ROBOT, "ok", {}, {"solve_key": "old_soft", "controller": "pd", "sim_contact": "mujoco",
                                                     "final_goal_error_m": 9.0})
        n = 0
        for solve in ("s_soft", "s_noslip"):
            for variant in ("mujoco", "smooth", "spring_damper"):
                for ctrl in ("open_loop", "pd"):
                    v = values[n % len(values)]
                    status = "failed" if n == 7 else "ok"
                    db.put("replays", f"r{n}", ROBOT, status, {"code": "new", "deps": {"numpy": "2"}},
                           {"solve_key": solve, "controller": ctrl, "sim_contact": variant, "final_goal_error_m": v,
                            "success": v is not None and v < 0.05, "base_rmse_m": v, "t_end_s": 2.0,
                            "time_to_divergence_s": None if n % 3 == 0 else 0.1 * n,
                            "interval_base_defect_rms_m": None if v is None else v / 100,
                            "error": "boom" if status == "failed" else None})
                    n += 1
    return {"cells": n}


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    folder = tmp_path_factory.mktemp("synthetic")
    info = _synthetic(folder)
    proc = _report(folder, "--out", folder / "site", "--json")
    assert proc.returncode == 0, proc.stderr
    with ResultsDB.read_only(folder) as db:
        info["replays"] = {r["key"]: r for r in db.rows("replays") if r["key"] != "r_old"}
    return {"folder": folder, "site": folder / "site", **info}


def test_synthetic_report_cells_and_superseded_rows(synthetic):
    from validate.report.data import extract

    blob = extract(synthetic["folder"])
    (rb,) = blob["robots"]
    assert rb["plans"] == ["soft/hermite_simpson", "hard_noslip/hermite_simpson", "hard_coulomb/hermite_simpson"]
    assert rb["variants"] == ["mujoco", "smooth", "spring_damper"] and rb["controllers"] == ["open_loop", "pd"]
    assert sorted(c["key"] for c in rb["cells"]) == sorted(synthetic["replays"])
    assert blob["superseded"] == {"solves": 1, "replays": 1}
    index = (synthetic["site"] / "index.html").read_text()
    assert "superseded" in index and "r_old" not in index
    page = (synthetic["site"] / "cells" / "r0.html").read_text()
    assert "none in the database" in page and "audit" in page


def test_scale_ends_and_missing_values():
    s = resolve("final_goal_error_m", [0.01], None)
    assert colour(1e-9, s) == colour(1e-3, s) == "#fde725"  # best end, clipped
    assert colour(50.0, s) == colour(1.0, s) == "#440154"  # worst end, clipped
    assert colour(None, s) == "#c8c8c8"
    t = resolve("time_to_divergence_s", [0.5], 2.0)
    assert (t["lo"], t["hi"]) == (0.0, 2.0) and colour(None, t) == colour(2.0, t) == "#fde725"
    d = resolve("interval_base_defect_rms_m", [2e-3, 4e-5], None)
    assert (d["lo"], d["hi"]) == (1e-5, 1e-2)
    b = resolve("success", [1, 0], None)
    assert colour(1, b) == "#fde725" and colour(0, b) == "#440154"


def test_synthetic_heatmap_colours_in_the_browser(synthetic, browser):
    """Fast browser check over values spanning every scale (the JS rule equals scale.py's)."""
    p = Page(browser)
    try:
        pg = p.open(synthetic["site"] / "index.html")
        blob = json.loads(pg.eval_on_selector("#report-data", "e => e.textContent"))
        scales = blob["robots"][0]["scales"]
        for metric in METRICS:
            pg.select_option(f'select.metric-select[data-robot="{ROBOT}"]', metric)
            cells = pg.eval_on_selector_all(f"#heatmap-{ROBOT} rect.hm-cell",
                                            "rs => rs.map(r => [r.dataset.key, r.dataset.value, r.getAttribute('fill')])")
            assert sorted(c[0] for c in cells) == sorted(synthetic["replays"])
            for key, value, fill in cells:
                row = synthetic["replays"][key]
                want = _db_value(row, metric) if row["status"] == "ok" else None
                assert _same(value, want), (metric, key, value, want)
                assert fill == (colour(want, scales[metric]) if row["status"] == "ok" else "#c8c8c8"), (metric, key)
        # the failed solve is a grey row across every panel
        assert pg.locator(f"#heatmap-{ROBOT} rect.hm-failed").count() == 2
        assert p.errors == []
        width = Page(browser, width=375)
        try:
            assert width.open(synthetic["site"] / "index.html").evaluate("document.scrollingElement.scrollWidth") <= 376
            assert width.errors == []
        finally:
            width.context.close()
    finally:
        p.context.close()


def test_a_second_task_gets_its_own_section_and_supersedes_nothing(tmp_path):
    """Two tasks of one robot in one database (``validate study --task``): the same (contact,
    scheme) cell of each is a plan of its own section (``<robot>-<task>``), newer solves of one
    task never supersede the other's, and each section holds its own replays."""
    from validate.report.data import extract

    with ResultsDB(tmp_path) as db:
        for key, task in (("s_default", "hop_forward"), ("s_step", "step_up")):
            db.put("solves", key, ROBOT, "ok", {"task": task, "code": "new"},
                   {"contact": "soft", "scheme": "hermite_simpson", "solve_status": "Solve_Succeeded", "success": True})
            time.sleep(0.01)
            db.put("replays", f"r_{key}", ROBOT, "ok", {"code": "new"},
                   {"solve_key": key, "controller": "mpc", "sim_contact": "mujoco", "final_goal_error_m": 0.01})
    blob = extract(tmp_path)
    sections = {rb["robot"]: rb for rb in blob["robots"]}
    assert set(sections) == {ROBOT, f"{ROBOT}-step_up"}
    assert [c["key"] for c in sections[ROBOT]["cells"]] == ["r_s_default"]
    assert [c["key"] for c in sections[f"{ROBOT}-step_up"]["cells"]] == ["r_s_step"]
    assert blob["superseded"] == {"solves": 0, "replays": 0}
