"""End to end: `snakemake -j2 --configfile .test/config.yaml` makes every expected file.

The outputs are counted against the dry run's job table rather than trusting the exit code
(snakemake issue 3023: rules silently not running on Python 3.11 with Snakemake 8+)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from cortex.io import load_dataset
from cortex.summary import SWEPT

REPO = Path(__file__).resolve().parents[1]


TEST_CONFIG = REPO / ".test" / "config.yaml"
PNG = b"\x89PNG\r\n\x1a\n"
FIGURES = ("convergence", "reference_neighbour", "accuracy_speed", "furrow_radius", "meridians", "stability_map",
           "viscosity_ratio", "shapes", "reachable_depth", "scaling")


def _snakemake(workdir, *args, timeout=600):
    exe = shutil.which("snakemake")
    if exe is None:
        pytest.skip("the `snakemake` executable is not on PATH (pip install -e . installs it)")
    cmd = [exe, "--cores", "2", "--snakefile", str(REPO / "Snakefile"), "--directory", str(workdir), *args,
           "--configfile", str(TEST_CONFIG)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return res, res.stdout + res.stderr


def job_counts(text):
    """rule -> count from the job-stats table of `snakemake -n`."""
    import re

    table = text[text.index("Job stats:"):]
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", table, re.M)}


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    """The test sweep run once: (work directory, job counts of its dry run, output of the run)."""
    work = tmp_path_factory.mktemp("e2e")
    res, text = _snakemake(work, "-n")
    assert res.returncode == 0, text[-3000:]
    counts = job_counts(text)
    res, text = _snakemake(work)
    assert res.returncode == 0, text[-4000:]
    return work, counts, text


@pytest.mark.slow
def test_every_expected_file(pipeline):
    work, counts, _ = pipeline
    out = work / "results"
    config = yaml.safe_load(TEST_CONFIG.read_text())
    runs = sorted((out / "runs").glob("base-*/*/*/*.nc"))
    # furrow 3D x 2 zeta_hat + 1D x 2; accuracy adds its reference (its grid repeats furrow runs);
    # the stability base (its own t_end) has its run.yaml, its cells bisect without trajectory files
    assert len(runs) == counts["simulate"] == 5
    assert len(list((out / "runs").glob("base-*/run.yaml"))) == counts["run_config"] == 2
    cases = sorted((out / "validation" / "cases").glob("*.nc"))
    assert len(cases) == counts["validate_sphere"] == 4 + 1 + 2  # + the viscosity-ratio grid's 1e3 at 42
    cells = sorted((out / "stability" / "cells").rglob("*.nc"))
    assert len(cells) == counts["stability_cell"] == 1
    for name in FIGURES:
        data = (out / "figures" / f"{name}.png").read_bytes()
        assert data[:8] == PNG and len(data) > 10_000, name
    gif = (out / "figures" / "furrow.gif").read_bytes()
    assert gif[:6] == b"GIF89a" and len(gif) > 10_000
    for path in ("validation/validation.nc", "validation/convergence.csv", "validation/reference_neighbour.nc",
                 "accuracy/accuracy.csv", "stability/stability.csv", "stability/stability.nc",
                 "validation/viscosity_ratio.nc", "validation/viscosity_ratio.csv",
                 "depth/depth.csv", "depth/depth.nc", "performance/scaling.csv",
                 "export/summary.csv", "export/summary.nc", "export/cortex_dataset.nc"):
        assert (out / path).stat().st_size > 0, path
    jobs = sum(n for rule, n in counts.items() if rule not in ("all", "total"))
    assert len(list((out / "logs").rglob("*.log"))) == jobs  # every job has its log ...
    assert len(list((out / "benchmarks").rglob("*.tsv"))) == jobs  # ... and its benchmark
    for run in runs:  # every run's log says how it ended
        log = (out / "logs" / run.relative_to(out)).with_suffix(".log").read_text()
        assert "status " in log, log[-500:]
    assert config["validation"]["sizes"] == [42, 162]


@pytest.mark.slow
def test_export_has_the_swept_coordinates(pipeline):
    work, _, _ = pipeline
    ds = load_dataset(work / "results/export/cortex_dataset.nc")
    assert ds.sizes["run"] == 5
    for name in SWEPT:
        assert ds[name].dims == ("run",), name
    assert sorted(set(ds["model"].values)) == ["3d", "axisymmetric"]
    assert sorted(set(ds["zeta_hat"].values)) == [3.0, 9.0]
    assert sorted(set(ds["dt"].values)) == [2.5e-3, 5e-3]
    for k in range(ds.sizes["run"]):  # each run's series are those of its own file
        run = load_dataset(work / str(ds["path"].values[k]))
        n = int(ds["n_times"].values[k])
        np.testing.assert_array_equal(ds["time"].values[k, :n], run["time"].values)
        np.testing.assert_array_equal(ds["furrow_radius"].values[k, :n], run["furrow_radius"].values)
        assert ds["status"].values[k] == run.attrs["status"]
        assert ds["final_furrow_radius"].values[k] == run["furrow_radius"].values[-1]
    furrow = (ds["study"] == "furrow") & (ds["dt"] == 5e-3) & (ds["zeta_hat"] == 9.0)
    three = ds.where(furrow & (ds["model"] == "3d"), drop=True)
    one = ds.where(furrow & (ds["model"] == "axisymmetric"), drop=True)
    # 3D at 162 nodes and 1D at 40 intervals agree to a few per cent at t = 0.04 (measured: 1.6 %)
    assert three["final_furrow_radius"].item() == pytest.approx(one["final_furrow_radius"].item(), rel=0.03)
    assert ds.attrs["Conventions"] == "CF-1.11" and "data_dictionary" in ds.attrs


@pytest.mark.slow
def test_stability_cell_is_bracketed(pipeline):
    """The one cell (explicit Euler, 162 nodes, to t = 0.1): 5e-3 stable, 2e-2 unstable (grid_mode),
    bisected to rtol 0.5 in 4 trials, the linear estimate beside it (measured 0.0200)."""
    import pandas as pd

    work, _, _ = pipeline
    table = pd.read_csv(work / "results/stability/stability.csv")
    assert len(table) == 1
    row = table.iloc[0]
    assert row["bracketed"] == 1 and row["dt_unstable"] / row["dt_max"] - 1 <= 0.5
    assert 5e-3 <= row["dt_max"] < row["dt_unstable"] <= 2e-2
    # the growing mode: flagged by the run (grid_mode) or by max|v^n| against the 5e-3 trial (diverged)
    assert row["cell_reason"].split(" at t = ")[0] in ("grid_mode", "diverged"), row["cell_reason"]
    # the initial-shape estimate (0.0200) is above the measured limit, within 2x (see tests/test_stability.py)
    assert row["dt_max"] < row["dt_linear"] < 2 * row["dt_unstable"]
    assert row["dt_ratio"] == pytest.approx(row["dt_max"] / row["dt_linear"])
    ds = load_dataset(work / "results/stability/stability.nc")
    assert ds.sizes["cell"] == 1 and set(ds["trial_outcome"].values[0]) == {"stable", "unstable"}


@pytest.mark.slow
def test_rerun_is_a_no_op_and_report_builds(pipeline):
    work, _, _ = pipeline
    res, text = _snakemake(work, "-n")
    assert res.returncode == 0 and "Nothing to be done" in text, text[-2000:]
    res, text = _snakemake(work, "--report", "results/report.html")
    assert res.returncode == 0, text[-3000:]
    html = (work / "results/report.html").read_text(errors="replace")
    for name in FIGURES:
        assert f"{name}.png" in html, name


def _browser():
    """A headless Chromium through selenium, or a skip naming what is missing."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (pip install -e '.[test]')")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if chromium is None or driver is None:
        pytest.skip("headless Chromium is not installed (Debian: apt-get install chromium chromium-driver)")
    opts = webdriver.ChromeOptions()
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--window-size=1400,1000"):
        opts.add_argument(flag)
    opts.binary_location = chromium
    return webdriver.Chrome(service=webdriver.ChromeService(driver), options=opts)


def test_report_shows_a_figure_in_a_real_browser(pipeline, tmp_path):
    """The report is a JavaScript app: navigate Furrow > Other > the furrow-radius figure and check
    that the browser draws it (a screenshot with the plot's pixels), not only the HTML text."""
    import time

    import matplotlib.image as mpimg
    from selenium.webdriver.common.by import By

    work, _, _ = pipeline
    report = work / "results/report.html"
    if not report.exists():
        res, text = _snakemake(work, "--report", "results/report.html")
        assert res.returncode == 0, text[-3000:]
    browser = _browser()
    try:
        browser.get(report.as_uri())

        def click(xpath):
            for _ in range(50):
                found = browser.find_elements(By.XPATH, xpath)
                if found:
                    found[0].click()
                    time.sleep(0.3)
                    return
                time.sleep(0.2)
            raise AssertionError(f"not in the report page: {xpath}")

        click("//a[normalize-space()='Furrow']")
        click("//a[normalize-space()='Other']")
        click("//tr[td[normalize-space()='results/figures/furrow_radius.png']]//a[@iconname='eye']")
        for _ in range(50):
            shown = [img for img in browser.find_elements(By.TAG_NAME, "img")
                     if "furrow_radius" in (img.get_attribute("src") or "")[:200] and img.is_displayed()]
            if shown:
                break
            time.sleep(0.2)
        assert shown, "the furrow-radius figure is not displayed"
        assert shown[0].size["width"] > 200 and shown[0].size["height"] > 200
        shot = tmp_path / "report.png"
        browser.save_screenshot(str(shot))
    finally:
        browser.quit()
    pixels = mpimg.imread(shot)[..., :3]
    figure = pixels[:, 400:]  # right of the report's side bar
    assert (figure.mean(axis=2) < 0.5).mean() > 0.005  # dark axes, ticks and curves are drawn
    assert (figure.std(axis=2) > 0.1).mean() > 0.001  # and the coloured curves
