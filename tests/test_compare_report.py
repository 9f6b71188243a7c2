"""``compare report``: bad input refused before any training; a run on tiny data writes
tables that hold numbers; ``--quick`` (the built-in default set, ray tracing included)
end to end; the HTML report in a real headless browser."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import require_module

require_module("torch", "a dependency of neural_gen, which compare trains")
require_module("cv2", "opencv, a dependency of compare")

import fmcw_sim as fs  # noqa: E402
from compare import cli  # noqa: E402
from compare.report import ReportSettings, run_report  # noqa: E402
from compare.sources import ReportError  # noqa: E402

TINY_RADAR = {"preset": "tef810x-paper", "position_m": [0, 0, 1], "samples_per_chirp": 64,
              "sample_rate_hz": 640000.0, "chirps_per_frame": 32, "range_bins": 32}


def tiny_config(seed, n=8, radar=TINY_RADAR, fidelity="rd-direct", objects=(1, 2)) -> dict:
    return {"radar": radar, "frames": 5, "n_sequences": n, "seed": seed,
            "objects": {"min": objects[0], "max": objects[1]},
            "class_mix": {"pedestrian": 0.5, "cyclist": 0.5}, "start_range_m": {"uniform": [1.5, 2.8]},
            "azimuth_deg": {"uniform": [-10.0, 10.0]}, "heading": {"towards": 0.5, "spread_deg": 10.0},
            "fidelity": fidelity, "noise": {"thermal": True}}


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("cmp")
    out = {}
    for name, cfg in {"a": tiny_config(1), "b": tiny_config(2, fidelity="frame"), "test": tiny_config(3, n=12),
                      "empty_boxes": tiny_config(4, n=2, objects=(0, 0))}.items():
        out[name] = fs.render_dataset_to_file(fs.dataset_config_from_dict(cfg), d / f"{name}.h5")
    big = dict(TINY_RADAR, chirps_per_frame=64)
    out["other_size"] = fs.render_dataset_to_file(fs.dataset_config_from_dict(tiny_config(5, n=2, radar=big)),
                                                  d / "other.h5")
    out["other_radar"] = fs.render_dataset_to_file(
        fs.dataset_config_from_dict(tiny_config(6, n=2, radar=dict(TINY_RADAR, bandwidth_hz=1.0e9))),
        d / "other_radar.h5")
    (d / "junk.h5").write_bytes(b"not hdf5")
    out["junk"] = d / "junk.h5"
    return out


TINY = dict(budgets=(2, 4), seeds=2, steps=6, batch=8, history=20, feature_epochs=1, max_feature_frames=100)


@pytest.fixture(scope="module")
def tiny_report(data, tmp_path_factory) -> tuple[dict, Path]:
    """The report of two tiny sources against a tiny test source (its folder holds the kept runs)."""
    out = tmp_path_factory.mktemp("tiny_report")
    res = run_report({"a": data["a"], "b": data["b"]}, ("test", data["test"]), out / "r", ReportSettings(**TINY),
                     log=None)
    return res, out


def test_report_on_tiny_data_holds_numbers(data, tiny_report):
    res, tmp_path = tiny_report
    md = (tmp_path / "r" / "report.md").read_text()
    for name in ("report.html", "results.json", "budget_curve.png", "examples.png", "marginals.png"):
        assert (tmp_path / "r" / name).stat().st_size > 0
    # every table row of the detection table has numbers where numbers belong
    det_rows = [line for line in md.splitlines() if line.startswith("| a |") or line.startswith("| test x 2 |")]
    assert len(det_rows) >= 3
    assert "nan" not in md.lower().replace("n/a", "") and "placeholder" not in md.lower()
    # the report states the rule it matched by (the default: IoU or centre inside the box)
    assert "hits an object when IoU >= 0.25 or the detection's centre lies inside the object's box" in md
    assert res["test"]["train_sequences"] + res["test"]["test_sequences"] == 12
    assert set(res["detection"]) == {"a", "b", "test x 2", "test x 4"}
    for d in res["detection"].values():
        assert len(d["runs"]) == 2 and all(0.0 <= r["detection_rate"] <= 1.0 for r in d["runs"])
        assert math.isfinite(d["summary"]["psnr_db"][0])
    for key in ("range_profile_db", "frechet", "kid", "floor_histogram_db"):
        v = res["realism"]["sources"]["a"][key]
        assert all(math.isfinite(v[k]) for k in ("value", "floor", "ceiling"))
    # box energy per frame of the sequence, and over every frame (simulated clean maps
    # keep their power in their boxes)
    be = res["realism"]["sources"]["a"]
    assert len(be["box_energy_by_frame"]) == res["test"]["frames_per_sequence"]
    assert be["box_energy"] > 0.9 and all(x is None or x > 0.9 for x in be["box_energy_by_frame"])
    assert "box energy (first to last frame)" in md
    assert res["cost"]["a"]["ms_per_frame"] > 0
    json.loads((tmp_path / "r" / "results.json").read_text())
    # the examples figure's denoised frames are of a held-out sequence with objects, kept
    # beside each run; a rerun reuses every run
    kept = [json.loads(p.read_text()) for p in (tmp_path / "r" / "runs").glob("*.json")]
    assert len(kept) == 2 * 4 and len({k["example_sequence"] for k in kept}) == 1
    again = run_report({"a": data["a"], "b": data["b"]}, ("test", data["test"]), tmp_path / "r",
                       ReportSettings(**TINY), log=None)
    for name, d in res["detection"].items():  # the same runs: even their training times
        assert [(r["detection_rate"], r["train_seconds"]) for r in again["detection"][name]["runs"]] == \
            [(r["detection_rate"], r["train_seconds"]) for r in d["runs"]]
    assert "ca-cfar" in res["cfar"] and "os-cfar" in res["cfar"]


def test_report_leads_with_fixed_false_alarm_detection_and_ap_with_intervals(data, tiny_report):
    """The first table: detection at 0.3 false alarms per frame and AP with 95 % intervals for
    every source and budget, the paper's figures beside; results.json carries every curve, the
    intervals, the breakdowns and the paired differences; the PR and FROC figure is written; a
    rerun with another matching IoU and other intervals reuses every kept run (their
    detections are kept) and scores them anew."""
    res, tmp_path = tiny_report
    md = (tmp_path / "r" / "report.md").read_text()
    headings = [ln for ln in md.splitlines() if ln.startswith("## ")]
    assert headings[0] == "## The answer: detection at 0.3 false alarms per frame"
    first = md[md.index(headings[0]):md.index(headings[1])]
    head = [ln for ln in first.splitlines() if ln.startswith("| trained on")][0]
    assert "detection at 0.3 FA / frame" in head and "| AP |" in head and "paper" in head
    for name in ("a", "b", "test x 2", "test x 4"):
        line = [ln for ln in first.splitlines() if ln.startswith(f"| {name} |")][0]
        assert len(re.findall(r"\d\.\d+ \[\d\.\d+, \d\.\d+\]", line)) >= 4, line
    assert "0.952 (synthetic only)" in first and "paired intervals" in first
    assert (tmp_path / "r" / "pr_froc.png").stat().st_size > 0
    ev = res["evaluation"]
    assert set(ev["detectors"]) == set(res["detection"]) and ev["n_boot"] == 1000
    assert set(ev["cfar"]) == {"ca-cfar", "os-cfar", "ca-cfar at a's FA", "os-cfar at a's FA"}
    for name, e in {**ev["detectors"], **ev["cfar"]}.items():
        for key in ("detection_at_0.1", "detection_at_0.3", "detection_at_1", "ap", "ap50", "detection_rate"):
            assert e[key]["lo"] - 1e-12 <= e[key]["estimate"] <= e[key]["hi"] + 1e-12, (name, key)
        assert len(e["froc"]["estimate"]) == len(ev["fa_grid"]) and len(e["pr"]["estimate"]) == 101
        assert any(k.startswith("group:class: pedestrian") for k in e)
    # the plain figures of every run are the end points of its curves
    for name, d in res["detection"].items():
        assert ev["detectors"][name]["detection_rate"]["per_seed"] == [r["detection_rate"] for r in d["runs"]]
    assert len(ev["differences"]) == 6 * 5 and all(set(x) >= {"a", "b", "lo", "hi", "real"} for x in ev["differences"])
    # CFAR at the best learnt detector's false-alarm rate: a raised threshold, fewer false alarms
    for kind in ("ca", "os"):
        m = res["cfar"][f"{kind}-cfar at a's FA"]
        assert m["raise_db"] >= 0.0 and m["log10_pfa"] <= res["cfar"][f"{kind}-cfar"]["log10_pfa"]
        assert m["false_alarms_per_frame"] <= res["cfar"][f"{kind}-cfar"]["false_alarms_per_frame"]
    assert len(list((tmp_path / "r" / "runs").glob("*.det.npz"))) == 2 * 4
    shutil.copytree(tmp_path / "r" / "runs", tmp_path / "r2" / "runs")
    again = run_report({"a": data["a"], "b": data["b"]}, ("test", data["test"]), tmp_path / "r2",
                       ReportSettings(**{**TINY, "n_boot": 50, "iou": 0.5}), log=None)
    for name, d in res["detection"].items():
        assert [r["train_seconds"] for r in again["detection"][name]["runs"]] == \
            [r["train_seconds"] for r in d["runs"]]
    assert again["evaluation"]["n_boot"] == 50 and again["settings"]["iou"] == 0.5


def test_report_shows_no_machine_path(data, tmp_path):
    """report.html and report.md name their sources by file name: no absolute path of
    this machine (the sources' folder, the report's, or any /dir/dir/... path outside the
    embedded images) appears in what a reader sees; the test source's file name does."""
    out = tmp_path / "r"
    run_report({"a": data["a"]}, ("test", data["test"]), out,
               ReportSettings(budgets=(2,), seeds=1, steps=1, batch=8, history=20, feature_epochs=1,
                              max_feature_frames=100), log=None)
    for name in ("report.html", "report.md"):
        text = re.sub(r"base64,[A-Za-z0-9+/=]+", "base64,", (out / name).read_text())
        for folder in (data["test"].parent.resolve(), out.resolve(), Path.home()):
            assert str(folder) not in text, (name, folder)
        assert re.findall(r"(?<![\w.:/<])/(?:[\w.+-]+/)+[\w.+-]+", text) == [], name
        assert data["test"].name in text, name


@pytest.mark.parametrize("case, message", [
    ("missing", "sources a=.*: no such file"),  # the library names its parameters (the CLI: --source)
    ("junk", "sources a=.*: not a dataset in the project's format"),
    ("sizes", "sources 'test' and 'a' have different map sizes: \\(32, 32\\) and \\(64, 32\\)"),
    ("radars", "sources 'test' and 'a' are of different radars: their range axis"),
    ("no_boxes", "test test=.*: the test source has no boxes"),
    ("budget", "budgets 50: larger than the test source's training part"),
])
def test_bad_input_is_refused_before_training(data, tmp_path, case, message):
    sources = {"a": data["a"]}
    test = ("test", data["test"])
    budgets = (2,)
    if case == "missing":
        sources = {"a": tmp_path / "nope.h5"}
    elif case == "junk":
        sources = {"a": data["junk"]}
    elif case == "sizes":
        sources = {"a": data["other_size"]}
    elif case == "radars":
        sources = {"a": data["other_radar"]}
    elif case == "no_boxes":
        test = ("test", data["empty_boxes"])
    elif case == "budget":
        budgets = (50,)
    with pytest.raises(ReportError, match=message):
        run_report(sources, test, tmp_path / "r", ReportSettings(**{**TINY, "budgets": budgets}), log=None)
    assert not (tmp_path / "r").exists()  # nothing written


def test_cli_bad_input(data, tmp_path, capsys):
    assert cli.main(["report", "--source", f"a={data['a']}", "-o", str(tmp_path / "r")]) == 2
    assert "--test NAME=PATH is required" in capsys.readouterr().err
    assert cli.main(["report", "--source", "a", "--test", f"t={data['test']}", "-o", str(tmp_path / "r")]) == 2
    assert "give NAME=PATH" in capsys.readouterr().err
    assert cli.main(["report", "--source", f"a={data['a']}", "--test", f"t={data['test']}", "--budgets", "0,x",
                     "-o", str(tmp_path / "r")]) == 2
    assert "--budgets" in capsys.readouterr().err
    # --seeds 0 is refused like --budgets 0 (it once meant the default 3): the library names
    # its parameter, the CLI its flag
    assert cli.main(["report", "--source", f"a={data['a']}", "--test", f"t={data['test']}", "--seeds", "0",
                     "-o", str(tmp_path / "r")]) == 2
    assert "compare: error: --seeds must be >= 1, got 0" in capsys.readouterr().err
    assert cli.main(["report", "--source", f"a={data['a']}", "--test", f"t={data['test']}", "--steps", "0",
                     "-o", str(tmp_path / "r")]) == 2
    assert "compare: error: --steps must be >= 1, got 0" in capsys.readouterr().err
    assert cli.main(["report", "--source", f"a={data['a']}", "--test", f"t={data['test']}", "--bootstrap", "0",
                     "-o", str(tmp_path / "r")]) == 2
    assert "compare: error: --bootstrap must be >= 1 (bootstrap resamples), got 0" in capsys.readouterr().err
    assert cli.main(["report", "--source", f"a={tmp_path / 'nope.h5'}", "--test", f"t={data['test']}",
                     "-o", str(tmp_path / "r")]) == 2
    assert f"compare: error: --source a={tmp_path / 'nope.h5'}: no such file" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_realism_against_measured_without_boxes(data, tmp_path):
    """A source against itself sits at the floor's scale; thermal noise alone at the
    ceiling's. The label-free statistics need no boxes and no common unit: the measured
    maps written again without boxes or clean maps, in ADC codes 160 dB over the dBm
    values, give the same distances."""
    from compare.realism import run_realism, statistics
    from fmcw_sim.dataset import DatasetWriter

    sources = {"same": data["test"], "a": data["a"], "noise only": data["empty_boxes"]}
    res = run_realism(("meas", data["test"]), sources, tmp_path / "z", log=None)
    same = res["sources"]["same"]
    keys = ("noise_histogram_db", "clutter_profile_db", "range_profile_db", "doppler_profile_db")
    for key in keys:
        assert same[key]["value"] == pytest.approx(0.0, abs=1e-9) and same[key]["floor"] > 0, key
        # the objects-free source is thermal noise alone: the ceiling's distance
        assert res["sources"]["noise only"][key]["relative"] == pytest.approx(1.0, abs=0.05), key
    with fs.open_dataset(data["test"]) as src:
        codes = tmp_path / "codes.h5"
        attrs = src.attrs.replace(source="measured", backend="measured", fidelity="measured",
                                  power_unit="dB re 1 ADC code^2")
        with DatasetWriter(codes, attrs, (src.n_sequences, src.n_frames) + src.map_shape, with_clean=False,
                           range_m=src.range_m, velocity_mps=src.velocity_mps) as w:
            for s in range(src.n_sequences):
                for f in range(src.n_frames):
                    w.write_frame(s, f, np.asarray(src.rd_db[s, f], np.float64) + 160.0)
            w.commit()
    with fs.open_dataset(codes) as c:
        assert c.rd_clean_db is None and all(len(c.frame_boxes(0, f)) == 0 for f in range(c.n_frames))
    coded = run_realism(("meas", codes), sources, tmp_path / "c", log=None)
    assert coded["measured"]["floor_db"] == pytest.approx(res["measured"]["floor_db"] + 160.0, abs=1e-3)
    for name in sources:
        for key in keys:
            for part in ("value", "floor", "ceiling"):
                assert coded["sources"][name][key][part] == pytest.approx(res["sources"][name][key][part],
                                                                          abs=1e-3), (name, key, part)
    assert res["measured"]["noise_std_db"] > 0 and (tmp_path / "z" / "realism.png").stat().st_size > 0
    assert "| a |" in (tmp_path / "z" / "realism.md").read_text()
    # statistics by hand: a flat map 3 dB over a floor of -100 everywhere but one row
    v = np.linspace(-2, 2, 5)
    m = np.full((1, 5, 4), -100.0)
    m[0, 2] = -90.0                      # the zero-Doppler row: clutter 10 dB over the floor
    st = statistics(m, v, moving_mps=1.0)
    assert st["floor_db"] == -100.0 and st["noise_std_db"] == 0.0
    assert st["clutter_profile_db"] == pytest.approx([10.0] * 4)
    with pytest.raises(ReportError, match="different map sizes"):
        run_realism(("meas", data["test"]), {"big": data["other_size"]}, tmp_path / "y", log=None)


def test_import_compare_loads_no_torch_or_cv2():
    import subprocess
    import sys

    code = ("import sys, compare, compare.metrics, compare.sources, compare.cli, compare.report; "
            "print([m for m in ('torch', 'cv2') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("quick") / "report"
    assert cli.main(["report", "--quick", "--reference", "one-place", "--neural-budgets", "2", "-o", str(out)]) == 0
    return out


def test_quick_report_end_to_end(quick_report):
    """The built-in default set (ray-traced reference, rd-direct, chirp, neural from the
    shipped checkpoint) on tiny sizes: every table is there and holds numbers."""
    md = (quick_report / "report.md").read_text()
    for heading in ("## The answer: detection at 0.3 false alarms per frame", "## Detection at fixed false-alarm rates",
                    "## Cost", "## Detection on the held-out test part", "## Realism against the test part"):
        assert heading in md
    res = json.loads((quick_report / "results.json").read_text())
    assert set(res["cost"]) == {"fast", "chirp", "neural", "reference"}
    assert res["cost"]["reference"]["backend"] == "raytrace" and res["cost"]["reference"]["fidelity"] == "chirp"
    assert res["cost"]["neural"]["training_s"] > 0
    assert "It is not a measurement" in md
    # the ray-traced reference is rendered by one worker per core into a finished store
    store = quick_report / "data" / "reference.zarr"
    assert json.loads((store / "manifest.json").read_text())["complete"] is True
    numbers = re.findall(r"\| (\d+\.\d+) \+- (\d+\.\d+)", md)
    assert len(numbers) > 10
    # every source's noise regime beside the test source's (the paper's 6.57 dB)
    own = res["noisy_input"]["by_source"]
    assert set(own) == {"fast", "chirp", "neural", "reference"}
    assert all(v is None or np.isfinite(v) for v in own.values()) and np.isfinite(own["reference"])
    assert "its own noisy PSNR (dB)" in md
    # the data-copying ratio: no source here was trained on the test source's training part
    # (the reference's own held-out maps neither), so each is near 1 (copies would be near 0)
    for name, r in res["realism"]["sources"].items():
        assert 0.6 < r["copying_ratio"]["value"] < 1.6 and 0.6 < r["copying_ratio"]["held_out"] < 1.6, name


def test_a_run_is_keyed_on_what_its_sources_hold(data, tmp_path):
    """A finished detector run is reused only for the same content: a copy of a source
    elsewhere is the same source; one rendered again into the same path (same size,
    other maps) is not, and only its own detectors are run again."""
    import shutil

    from compare.sources import source_identity

    copy = tmp_path / "copy.h5"
    shutil.copy(data["b"], copy)
    assert source_identity(copy) == source_identity(data["b"])
    b = tmp_path / "b.h5"
    fs.render_dataset_to_file(fs.dataset_config_from_dict(tiny_config(2, fidelity="frame")), b)
    first = run_report({"a": data["a"], "b": b}, ("test", data["test"]), tmp_path / "r1",
                       ReportSettings(**{**TINY, "budgets": (2,)}), log=None)
    b.unlink()
    fs.render_dataset_to_file(fs.dataset_config_from_dict(tiny_config(9, fidelity="frame")), b)
    assert source_identity(b) != source_identity(copy)
    (tmp_path / "r1" / "report.md").unlink()  # make the report again over the kept runs
    again = run_report({"a": data["a"], "b": b}, ("test", data["test"]), tmp_path / "r1",
                       ReportSettings(**{**TINY, "budgets": (2,)}), log=None)

    def times(res, name):
        return [r["train_seconds"] for r in res["detection"][name]["runs"]]

    assert times(again, "a") == times(first, "a") and times(again, "test x 2") == times(first, "test x 2")
    assert times(again, "b") != times(first, "b")


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


def test_html_report_in_a_headless_browser(quick_report):
    """Opened in headless Chromium (Selenium): every image decoded, every table
    present, no console errors; a screenshot for docs/img."""
    webdriver = require_module("selenium.webdriver", "in the test extra: pip install -e '.[test]'")
    if _chromium() is None or shutil.which("chromedriver") is None:
        if __import__("os").environ.get("CI") == "true":
            pytest.fail("CI must have chromium and chromedriver (.ci/system-deps.sh installs them)")
        pytest.skip("no chromium / chromedriver (apt-get install chromium chromium-driver)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = _chromium()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,2400"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = webdriver.ChromeService(executable_path=shutil.which("chromedriver"))
    driver = webdriver.Chrome(options=opts, service=service)
    try:
        driver.get((quick_report / "report.html").resolve().as_uri())
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.alt]);")
        assert len(images) >= 4 and all(c and w > 0 for c, w, _ in images), images
        assert "pr_froc.png" in [alt for _, _, alt in images]     # the PR and FROC curves
        n_tables = driver.execute_script("return document.querySelectorAll('table').length;")
        assert n_tables >= 3
        cells = driver.execute_script(
            "return Array.from(document.querySelectorAll('td')).map(td => td.textContent);")
        assert any(re.match(r"\d+\.\d+ \+- \d+\.\d+", c) for c in cells)
        assert any(re.match(r"\d\.\d+ \[\d\.\d+, \d\.\d+\]", c) for c in cells)   # intervals
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == []
        shot = quick_report / "report_screenshot.png"
        driver.save_screenshot(str(shot))
        assert shot.stat().st_size > 10_000
    finally:
        driver.quit()


def test_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"compare {fs.__version__}"


def test_a_held_out_part_of_one_sequence_is_refused_before_training(data, tmp_path):
    """The realism floor halves the held-out part: one held-out sequence is a clear error
    naming the test source, before anything is trained or written (was a torch.cat crash)."""
    with pytest.raises(ReportError, match=r"test: test holds 12 sequences, of which 1 held out; the held-out part "
                                          r"needs at least 2"):
        run_report({"a": data["a"]}, ("test", data["test"]), tmp_path / "r",
                   ReportSettings(**{**TINY, "test_fraction": 0.05}), log=None)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("field, value, message", [
    ("seeds", 0, r"seeds must be >= 1, got 0"),
    ("steps", 0, r"steps must be >= 1, got 0"),
    ("budgets", (0,), r"budgets must be integers >= 1 \(sequences of the test source\), got \(0,\)"),
    ("iou", 0.0, r"iou must be in \(0, 1\], got 0.0"),
    ("n_boot", 0, r"n_boot must be >= 1 \(bootstrap resamples\), got 0"),
    ("ci_level", 1.0, r"ci_level must lie in \(0, 1\), got 1.0"),
])
def test_report_settings_name_the_parameter(field, value, message):
    with pytest.raises(ReportError, match=message):
        ReportSettings(**{field: value})


@pytest.mark.parametrize("value, expected", [("1", 1), (" 3 ", 3), ("0", None), ("", None), ("two", None)])
def test_reference_workers_follow_the_processes_cpu_budget(monkeypatch, value, expected):
    """OMP_NUM_THREADS, where a positive integer, is the CPU budget (Dask's workers and a
    parallel test run set it): the reference is rendered by that many processes; else one
    per core of the process's affinity."""
    import os

    from compare.defaults import reference_workers

    monkeypatch.setenv("OMP_NUM_THREADS", value)
    assert reference_workers() == (expected or len(os.sched_getaffinity(0)))


def test_the_dynamic_range_spans_what_it_is_told(data, tmp_path, capsys):
    """``--span-db``: the window every map is read in runs that many dB below the test
    source's training peak (the paper's 60 by default); out of [10, 200] dB it is an error
    naming the flag."""
    from compare.report import _dynamic_range
    from compare.sources import load_source

    src = load_source("test", data["test"])
    peak = np.ceil(src.clean.max())
    for span in (60.0, 80.0):
        dr = _dynamic_range(src, span)
        assert (dr.floor_db, dr.ceiling_db) == (peak - span, peak)
    with pytest.raises(ReportError, match=r"span_db must lie in \[10, 200\]"):
        ReportSettings(span_db=5.0)
    assert cli.main(["report", "--source", f"a={data['a']}", "--test", f"t={data['test']}", "--span-db", "300",
                     "-o", str(tmp_path / "r")]) == 2
    assert "--span-db must lie in [10, 200]" in capsys.readouterr().err


def test_the_share_of_objects_under_the_windows_floor(data, tiny_report):
    """The report says how many held-out objects peak under its window's floor (none of
    them can be found): each object's strongest clean bin in its box, an object split at
    +-v_max by its stronger part; all of them under a floor above the strongest, none
    under one below the weakest."""
    from compare.report import _objects_under_floor
    from compare.sources import load_source
    from fmcw_sim.db import DynamicRange

    src = load_source("test", data["test"])
    peaks: dict = {}
    for s, f, t, _, d0, d1, r0, r1 in src.boxes.tolist():
        peaks[(s, f, t)] = max(peaks.get((s, f, t), -np.inf), float(src.clean[s, f, d0:d1 + 1, r0:r1 + 1].max()))
    p = np.array(list(peaks.values()))
    for floor in (p.min() - 1.0, float(np.median(p)), p.max() + 1.0):
        got = _objects_under_floor(src, DynamicRange(floor, floor + 60.0))
        assert got == pytest.approx(np.mean(p < floor))
    assert _objects_under_floor(src, DynamicRange(p.max() + 1.0, p.max() + 61.0)) == 1.0
    assert _objects_under_floor(src, DynamicRange(p.min() - 1.0, p.min() + 59.0)) == 0.0
    res, out = tiny_report
    u, f = res["test"]["objects_under_floor"], res["test"]["floors_in_window"]
    assert 0.0 <= u <= 1.0 and 0.0 <= f <= 1.0
    md = (out / "r" / "report.md").read_text()
    assert f"{100 * u:.1f} % of the held-out objects peak under its floor" in md
    assert f"the noise floor of {100 * f:.1f} % of the held-out sequences shows" in md


def test_the_share_of_sequences_whose_floor_shows(data):
    """A sequence's noise floor shows when its noisy maps' median lies inside the window:
    every one under a window whose floor is below the lowest median, none above the
    highest, and between them the share of medians above the cut (neither 0 nor 1)."""
    from compare.report import _floors_in_window
    from compare.sources import load_source
    from fmcw_sim.db import DynamicRange

    src = load_source("test", data["test"])
    med = np.median(src.noisy.reshape(src.n_sequences, -1), axis=1)
    assert _floors_in_window(src, DynamicRange(med.min() - 1.0, med.max() + 60.0)) == 1.0
    assert _floors_in_window(src, DynamicRange(med.max() + 1.0, med.max() + 61.0)) == 0.0
    cut = float(np.sort(med)[len(med) // 2 - 1])
    assert _floors_in_window(src, DynamicRange(cut, cut + 60.0)) == pytest.approx(np.mean(med > cut))
    assert 0.0 < _floors_in_window(src, DynamicRange(cut, cut + 60.0)) < 1.0


def test_floor_normalised_input_makes_a_receivers_floor_level_irrelevant(data, tmp_path):
    """``input_normalisation="floor"``: every map shifted so that its median sits at the test
    source's training floor, its clean twin alike, so a source 20 dB hotter everywhere (a
    receiver with a 20 dB higher noise figure and gain) is the same input, exactly; the
    report states it and keys its runs apart from the fixed-range ones."""
    from compare.report import _detector_input
    from compare.sources import load_source

    src = load_source("a", data["a"])
    hot = src.subset(np.arange(src.n_sequences))
    hot = type(src)(**{**hot.__dict__, "noisy": hot.noisy + 20.0, "clean": hot.clean + 20.0})
    st = ReportSettings(**{**TINY, "input_normalisation": "floor"})
    n1, t1, _ = _detector_input(src, st, -135.0)
    n2, t2, _ = _detector_input(hot, st, -135.0)
    np.testing.assert_allclose(n1, n2, atol=1e-4)
    np.testing.assert_allclose(t1, t2, atol=1e-4)
    med = np.median(n1.reshape(*n1.shape[:2], -1), axis=-1)
    np.testing.assert_allclose(med, -135.0, atol=1e-4)
    # the clean twin moves with its noisy map: an object's height over the floor is kept
    np.testing.assert_allclose((t1 - n1).max(axis=(-2, -1)), (src.clean - src.noisy).max(axis=(-2, -1)), atol=1e-3)
    n0, t0, _ = _detector_input(src, ReportSettings(**TINY), -135.0)
    assert n0 is src.noisy
    res = run_report({"a": data["a"]}, ("test", data["test"]), tmp_path / "r",
                     ReportSettings(**{**TINY, "budgets": (2,), "seeds": 1, "input_normalisation": "floor"}), log=None)
    md = (tmp_path / "r" / "report.md").read_text()
    assert f"sits at {res['floor_level_db']:.1f} dBm" in md and res["settings"]["input_normalisation"] == "floor"
    with pytest.raises(ReportError, match="input_normalisation must be 'range' or 'floor'"):
        ReportSettings(input_normalisation="median")


def test_streets_reference_draws_places_and_front_ends_none_of_the_training_sets_has():
    """The streets reference (the default): the full reference visits 100 drawn streets (>= 100), each
    sequence with a front end of its own; ``fast-streets`` (rd-direct, the image method in
    its own 200 streets, drawn front ends) shares none of its places."""
    from compare import defaults

    ref = fs.dataset_config_from_dict(defaults.config("reference", defaults.SIZES["reference-streets"][0],
                                                      world="streets"))
    fast = fs.dataset_config_from_dict(defaults.config("fast-streets", defaults.SIZES["fast-streets"][0]))
    assert ref.n_places == 100 and fast.n_places == 200
    assert max(defaults.BUDGETS_STREETS) == 0.8 * defaults.SIZES["reference-streets"][0]  # its training part
    assert ref.backend == "raytrace" and fast.backend == "analytic" and fast.fidelity == "rd-direct"
    places = [ref.sequence_scene(10 * k).environment for k in range(3)]
    theirs = [fast.sequence_scene(5 * k).environment for k in range(3)]
    assert len({p.model_dump_json() for p in places + theirs}) == 6
    # a front end per sequence, phase noise included where the reference draws it
    imps = [ref.sequence_scene(s).impairments for s in range(12)]
    assert len({(i.adc.bits if i.adc else None, i.leakage.power_dbm) for i in imps}) > 6
    assert any(i.phase_noise is not None for i in imps)
    assert all(fast.sequence_scene(s).impairments.phase_noise is None for s in range(12))
    with pytest.raises(ValueError, match="world.*allowed: streets, one-place"):
        defaults.config("reference", 4, world="moon")


def test_fast_streets_renders_its_streets_static_returns(tmp_path):
    """fast-streets at rd-direct carries the street's static returns (the zero-Doppler row
    holds more than free space gives) at about free space's cost."""
    from compare import defaults
    from fmcw_sim.dataset import open_dataset

    c = defaults.config("fast-streets", 2)
    p = tmp_path / "fs.h5"
    fs.render_dataset_to_file(fs.dataset_config_from_dict(c), p)
    free = defaults.config("fast", 2)
    q = tmp_path / "free.h5"
    fs.render_dataset_to_file(fs.dataset_config_from_dict(free), q)
    with open_dataset(p) as d, open_dataset(q) as e:
        zd = d.map_shape[0] // 2
        street = np.asarray(d.rd_clean_db[:, :, zd, 2:])
        freesp = np.asarray(e.rd_clean_db[:, :, zd, 2:])
        assert np.median(street) > np.median(freesp) + 20.0  # the street's clutter, walls, cars


def test_a_test_source_of_many_places_is_split_by_whole_places(tmp_path):
    """A detector trained on a street reference's training part must meet the held-out
    streets as new ones: sequences of one drawn place share a place number, and the split
    holds out whole places; a one-place source is split by sequence as before."""
    from compare import defaults
    from compare.sources import load_source, split_sequences

    c = defaults.config("fast-streets", 12)
    c["sequences_per_place"], c["frames"] = 2, 1
    p = tmp_path / "streets.h5"
    fs.render_dataset_to_file(fs.dataset_config_from_dict(c), p)
    src = load_source("streets", p)
    np.testing.assert_array_equal(src.places, np.repeat(np.arange(6), 2))
    train, test = split_sequences(12, 0.3, seed=0, groups=src.places)
    assert len(test) == 4 and not set(src.places[train]) & set(src.places[test])
    assert sorted(np.concatenate([train, test]).tolist()) == list(range(12))
    np.testing.assert_array_equal(src.subset(test).places, src.places[test])
    one = np.zeros(12, np.int64)  # every sequence in one place: by sequence, as without places
    for a, b in zip(split_sequences(12, 0.3, seed=0, groups=one), split_sequences(12, 0.3, seed=0)):
        np.testing.assert_array_equal(a, b)


def test_report_refuses_reference_with_sources(tmp_path, capsys):
    assert cli.main(["report", "--source", f"a={tmp_path / 'a.h5'}", "--test", f"t={tmp_path / 't.h5'}",
                     "--reference", "streets", "-o", str(tmp_path / "r")]) == 2
    assert "--reference" in capsys.readouterr().err


@pytest.mark.slow
def test_quick_report_in_streets(tmp_path):
    """The default set (the streets reference) on tiny sizes (ray tracing two drawn
    streets): fast-streets joins the sources, the notes say what the reference is, and the
    maps are read in the streets' 80 dB."""
    out = tmp_path / "report"
    assert cli.main(["report", "--quick", "-o", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["settings"]["span_db"] == 80.0
    assert set(res["cost"]) == {"fast", "fast-streets", "chirp", "neural", "reference"}
    assert "drawn streets" in (out / "report.md").read_text()



def test_quick_report_asks_the_papers_question_of_the_generator(quick_report):
    """--neural-budgets on the quick sizes: for budget k the shipped generator is fine-tuned
    on the same k training sequences as "reference x k", written without their clean maps,
    its targets made by the denoiser trained on a simulated source's pairs (fast's here);
    its samples train a detector whose row and paired difference with "reference x k" are
    in the report, with the cost. The samples' noise and clean background are the k
    sequences' scene: each clean map holds the denoised targets' bins beside the
    generator's objects."""
    from neural_gen.checkpoint import default_checkpoint, load_config
    from neural_gen.train import denoised_target

    res = json.loads((quick_report / "results.json").read_text())
    det = res["detection"]["neural from 2"]
    assert det["neural_budget"] == 2 and det["budget"] is None
    k2 = quick_report / "neural_budget" / "k2"
    with fs.open_dataset(k2 / "measured.h5") as m:
        assert m.rd_clean_db is None and m.n_sequences == 2
    cfg = load_config(k2 / "run" / "checkpoint")
    assert cfg["measured"] == ["measured.h5"] and cfg["iteration"] == 3 and cfg["architecture"] == "frames"
    assert cfg["init"]["iterations"] == load_config(default_checkpoint())["total_iterations"]  # the shipped chain
    nb = res["neural_budget"]
    assert nb["denoiser"]["source"] == "fast" and nb["budgets"]["2"]["iterations"] == 3
    # the seconds each kept piece took are recorded when it is made, for a rerun to report
    made = json.loads((quick_report / "neural_budget" / "cost.json").read_text())
    assert set(made) == {"denoiser", "sample k2 scene"} and all(v > 0 for v in made.values())
    assert nb["noise"] == "scene"
    assert nb["denoiser"]["seconds"] == made["denoiser"]
    assert nb["budgets"]["2"]["sample_seconds"] == made["sample k2 scene"]
    targets = denoised_target(k2 / "run", 0, k2 / "measured.h5")
    with fs.open_dataset(k2 / "neural-scene.h5") as ds, fs.open_dataset(targets) as t:
        assert ds.attrs.extra["noise"] == f"scene:{targets.name}" and ds.attrs.extra["noise_per"] == "sequence"
        # outside every box, a clean bin is one of the targets' clean bins there (in power
        # beside the generator's near-empty output): at or above the targets' lowest
        assert np.all(np.asarray(ds.rd_clean_db[...]) >= np.asarray(t.rd_clean_db[...]).min() - 1e-3)
    pairs = {(d["a"], d["b"]) for d in res["evaluation"]["differences"]}
    assert ("neural from 2", "reference x 2") in pairs or ("reference x 2", "neural from 2") in pairs
    md = (quick_report / "report.md").read_text()
    assert "**Neural from k**" in md and "| neural from 2 |" in md and "min in all (this run:" in md
    assert "their own scene: each bin from one of their frames where it is object-free" in md
    with pytest.raises(ReportError, match="neural_budgets must be integers >= 1"):
        ReportSettings(neural_budgets=(0,))


def test_neural_from_k_can_take_the_simulators_noise(quick_report, tmp_path):
    """--neural-noise simulated or object-free: the kept fine-tune and denoiser are reused,
    the samples (each a file of its own beside the scene's) carry the simulator's empty
    maps, or the k sequences' bins with the generator's clean maps alone; the CLI's
    choices are the library's."""
    from compare.neural_budget import neural_budget_jobs
    from compare.report import NEURAL_NOISES
    from compare.sources import load_source, split_sequences

    work = tmp_path / "neural_budget"
    shutil.copytree(quick_report / "neural_budget", work)
    data = quick_report / "data"
    srcs = {n: load_source(n, data / f"{n}.h5") for n in ("fast", "chirp")}
    tst = load_source("reference", data / "reference.zarr")
    train_idx, _ = split_sequences(tst.n_sequences, 0.2, seed=0, groups=tst.places)
    st = ReportSettings(quick=True, budgets=(2,), neural_budgets=(2,), neural_iterations=3, neural_noise="simulated",
                        neural_sequences=2)
    jobs, cost = neural_budget_jobs(tmp_path, srcs, tst, tst.subset(train_idx), st, log=lambda *_: None)
    assert cost["noise"] == "simulated" and cost["budgets"][2]["iterations"] == 3
    assert (work / "k2" / "neural-simulated.h5").is_file() and (work / "k2" / "neural-scene.h5").is_file()
    with fs.open_dataset(work / "k2" / "neural-simulated.h5") as ds:
        assert ds.n_sequences == 2 and ds.rd_clean_db is not None and ds.attrs.extra["noise"] == "simulated"
    st_free = ReportSettings(quick=True, budgets=(2,), neural_budgets=(2,), neural_iterations=3,
                             neural_noise="object-free", neural_sequences=2)
    neural_budget_jobs(tmp_path, srcs, tst, tst.subset(train_idx), st_free, log=lambda *_: None)
    with fs.open_dataset(work / "k2" / "neural.h5") as ds:  # the object-free samples' file name of before
        assert ds.attrs.extra["noise"] == "object-free:measured.h5"
    made = json.loads((work / "cost.json").read_text())
    assert made["sample k2 simulated"] == cost["budgets"][2]["sample_seconds"] > 0
    assert cost["denoiser"]["seconds"] == made["denoiser"]  # reused, its recorded cost
    choices = next(a.choices for a in cli.build_parser()._subparsers._group_actions[0].choices["report"]._actions
                   if a.dest == "neural_noise")
    assert tuple(choices) == NEURAL_NOISES
    with pytest.raises(ReportError, match="neural_noise must be one of scene, object-free, simulated"):
        ReportSettings(neural_noise="street")


def test_the_neural_budget_ledger_keeps_what_kept_work_cost(tmp_path):
    """A piece of kept work reports the seconds it took when it was made, across reruns;
    one made before the ledger existed reports NaN (unknown), never 0."""
    from compare.neural_budget import _Ledger

    a = _Ledger(tmp_path / "cost.json")
    assert np.isnan(a.seconds("denoiser"))
    a.record("denoiser", 111.0)
    b = _Ledger(tmp_path / "cost.json")
    assert b.seconds("denoiser") == 111.0 and np.isnan(b.seconds("sample k10"))
    (tmp_path / "cost.json").write_text("{not json")
    assert np.isnan(_Ledger(tmp_path / "cost.json").seconds("denoiser"))
