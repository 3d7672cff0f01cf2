"""Tests of scripts/damage_transfer.py's report: each condition held out with its mirror."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import REPO

CONDITIONS = ("LF_missing", "LM_missing", "RF_missing", "RM_missing")


def state() -> dict:
    # cross[condition][i]: the gait learned for CONDITIONS[i] rolled out under condition
    cross = {"LF_missing": [0.5, 0.1, 0.3, 0.2], "LM_missing": [0.0, 0.6, -1.0, 0.4],
             "RF_missing": [0.2, 0.3, 0.7, -0.5], "RM_missing": [0.1, 0.2, 0.0, 0.8]}
    doc = {"provenance": {}, "gaits": {}, "cross": {}}
    for preset in ("normal", "tall"):
        for c in CONDITIONS:
            doc["gaits"][f"{preset}_{c}"] = {"params": [0.0] * 48}
            doc["cross"][f"{preset}_{c}"] = cross[c]
    return doc


def test_the_report_holds_each_condition_out_with_its_mirror(tmp_path):
    (tmp_path / "state.json").write_text(json.dumps(state()))
    done = subprocess.run([sys.executable, str(REPO / "scripts" / "damage_transfer.py"),
                           "--out", str(tmp_path), "--report-only"], cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    report = (tmp_path / "report.md").read_text()
    reference = json.loads((REPO / "results/adapt/checkpoint.json").read_text())[
        "references"]["normal"]["fresh_median"]
    # LF held out with RF: only the LM and RM gaits may be offered; a prior's first is the
    # higher mean over the remaining conditions (LM 0.6 on LM, RM 0.8 on RM: each gait is
    # judged on the other's condition only, LM gait 0.2, RM gait 0.4), so the RM gait
    assert (f"| LF_missing | 0.50 | 0.20 (RM_missing) | 0.20 | 0.20 | {0.5 / reference:.2f} "
            f"| {0.2 / reference:.2f} | {0.2 / reference:.2f} |") in report
    # LM held out with RM: the LF gait (mean 0.2 on RF) against the RF gait (0.3 on LF)
    assert "| LM_missing | 0.60 | -1.00 (RF_missing) | 0.00 | 0.00 |" in report
    assert report.count("Single legs, median fraction of the intact reference") == 2
    # first - own per condition: -0.3, -1.6, -1.2, -0.8, all below 0
    assert ("The first transferred gait loses to the gait learned for the damage itself, "
            "across the 4 conditions: -0.975 [") in report
