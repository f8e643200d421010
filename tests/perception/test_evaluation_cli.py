"""``wildlive eval`` end to end on the TUD sequences."""

from __future__ import annotations

import json
from pathlib import Path

import motmetrics
import pytest

from autonomy.cli import main
from tests.helpers import shared_file

MOTMETRICS_DATA = Path(motmetrics.__file__).parent / "data"
SEQUENCES = ("TUD-Campus", "TUD-Stadtmitte")


@pytest.fixture
def pred_folder(tmp_path) -> Path:
    folder = tmp_path / "pred"
    folder.mkdir()
    for sequence in SEQUENCES:
        source = MOTMETRICS_DATA / sequence / "test.txt"
        if not source.is_file():
            pytest.skip(f"motmetrics package data {source} is absent")
        (folder / f"{sequence}.txt").write_bytes(source.read_bytes())
    return folder


def test_table_lists_sequences_overall_and_mean(pred_folder, capsys):
    assert main(["eval", "--gt", str(shared_file("mot/gt")), "--pred", str(pred_folder)]) == 0
    out = capsys.readouterr().out
    header = next(line for line in out.splitlines() if line.startswith("sequence"))
    columns = ["MOTA", "IDF1", "IDP", "IDR", "IDSW", "FP", "FN", "MOTP", "MT", "ML", "HOTA", "DetA", "AssA"]
    assert header.split()[1:] == columns
    campus = next(line for line in out.splitlines() if line.startswith("TUD-Campus")).split()
    assert campus[1:3] == ["0.5265", "0.5577"]
    assert campus[5:8] == ["7", "13", "150"]
    assert campus[11] == "0.3914"
    assert any(line.startswith("OVERALL") for line in out.splitlines())
    assert any(line.startswith("MEAN") for line in out.splitlines())


def test_json_has_a_key_per_sequence_plus_overall_and_mean(pred_folder, capsys):
    gt = shared_file("mot/gt")
    assert main(["eval", "--gt", str(gt), "--pred", str(pred_folder), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert list(report) == [*SEQUENCES, "overall", "mean"]
    stadtmitte = report["TUD-Stadtmitte"]
    assert (stadtmitte["fp"], stadtmitte["fn"], stadtmitte["idsw"]) == (45, 452, 7)
    assert round(stadtmitte["mota"], 4) == 0.5640
    assert round(stadtmitte["idf1"], 4) == 0.6446
    assert round(stadtmitte["hota"], 4) == 0.3978
    assert report["overall"]["fp"] == 58


def test_single_files_and_lenient_iou(pred_folder, capsys):
    gt = shared_file("mot/gt/TUD-Campus/gt/gt.txt")
    pred = pred_folder / "TUD-Campus.txt"
    assert main(["eval", "--gt", str(gt), "--pred", str(pred), "--json"]) == 0
    strict = json.loads(capsys.readouterr().out)["TUD-Campus"]
    assert main(["eval", "--gt", str(gt), "--pred", str(pred), "--iou", "0.1", "--json"]) == 0
    lenient = json.loads(capsys.readouterr().out)["TUD-Campus"]
    assert lenient["fn"] < strict["fn"] and lenient["fp"] < strict["fp"]
    assert lenient["mota"] > strict["mota"]


def test_missing_file_exits_non_zero_with_a_clear_message(pred_folder, tmp_path, capsys):
    missing = tmp_path / "nowhere" / "gt.txt"
    assert main(["eval", "--gt", str(missing), "--pred", str(pred_folder)]) == 2
    err = capsys.readouterr().err
    assert f"{missing}: no such ground truth file or folder" in err


def test_malformed_line_exits_non_zero_naming_file_and_line(tmp_path, capsys):
    gt = shared_file("mot/gt/TUD-Campus/gt/gt.txt")
    bad = tmp_path / "TUD-Campus.txt"
    bad.write_text("1,3,113.8,274.5,57.3,130.0,-1,-1,-1,-1\n\n3,1,5,5\n")
    assert main(["eval", "--gt", str(gt), "--pred", str(bad)]) == 2
    assert f"{bad}:3: expected at least 6 comma-separated values, got 4" in capsys.readouterr().err


def test_iou_out_of_range_is_a_usage_error(pred_folder, capsys):
    assert main(["eval", "--gt", str(shared_file("mot/gt")), "--pred", str(pred_folder), "--iou", "1.5"]) == 2
    assert "--iou must be in (0, 1]" in capsys.readouterr().err
