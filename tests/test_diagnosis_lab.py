"""The diagnosis on runs another lab's world made: scripts/labworld shares
no code with drawing_drake, and writes its run logs as docs/design.md
describes them."""

import csv
import sys

import numpy as np
import pytest

from drawing_drake.diagnosis.diagnose import diagnose
from tests.helpers import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
import labworld  # noqa: E402


@pytest.fixture(scope="module")
def lab_sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("lab")
    return {
        label: labworld.make_set(
            root / label, labworld.case(label)[2], runs=6, sensor="quiet"
        )
        for label in ("none", "tip_offset")
    }


@pytest.mark.slow
def test_the_labs_effect_free_runs_are_within_noise_on_force_and_width(
    lab_sets,
):
    report = diagnose(lab_sets["none"], jobs=2, progress=False).report
    per_signal = report["verdict"]["per_signal"]
    assert set(per_signal) == {"pose", "force", "width"}
    for signal in ("force", "width"):
        assert per_signal[signal]["status"] == "within_noise"
        assert per_signal[signal]["reason"] in (
            "not detectable",
            "not material",
            "not detectable, not material",
        )
        gap = report["gap"][signal]
        assert gap["floor"] == max(gap["resolvable"], gap["tolerance"])
    assert all(run["replayed"] for run in report["runs"])


def _spin_the_pencil(run_directory):
    """Rewrite plan.csv's psi to turn the tilted pencil half a turn every
    sample: a motion no UR5e wrist follows."""
    path = run_directory / "plan.csv"
    with path.open() as f:
        rows = list(csv.DictReader(f))
    for k, row in enumerate(rows):
        row["psi"] = repr(float(np.pi / 2 * (k % 2)))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


@pytest.mark.slow
def test_a_run_the_station_cannot_replay_is_noted_not_refused(lab_sets):
    runs = lab_sets["tip_offset"]
    # The tilted pencil's run: a round tip's wrist ignores psi.
    spun = next(r for r in runs if r.name.endswith("_g50"))
    _spin_the_pencil(spun)
    report = diagnose(runs, jobs=2, progress=False).report
    replayed = {r["name"]: r["replayed"] for r in report["runs"]}
    assert replayed[spun.name] is False
    assert sum(replayed.values()) == len(runs) - 1
    (note,) = report["notes"]
    assert note.startswith(f"{spun.name}: not replayed")
    assert "rad/s" in note or "limit" in note
    # The stages that need no replay still answer: the tip offset is named.
    width = report["verdict"]["per_signal"]["width"]
    assert width["status"] == "explained"
    assert width["effects"] == ["tip_offset"]
