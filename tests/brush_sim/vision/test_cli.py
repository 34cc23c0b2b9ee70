"""`brush-sim scan-synth` and `brush-sim detect` end to end on a small patch."""

from __future__ import annotations

import numpy as np

from brush_sim.cli import main
from brush_sim.vision.io import Clamps, load_clamps, load_scan, save_clamps
from brush_sim.vision.synth import random_pattern


def test_scan_synth_then_detect_reports_precision_recall(tmp_path, capsys):
    c = 2 * np.pi * 0.05
    pat = random_pattern(count=120, circumference=0.02, width=0.02, min_distance=1.1e-3, seed=9,
                         margin=0.6e-3)
    save_clamps(tmp_path / "pat.csv", Clamps(u=pat[:, 0], v=pat[:, 1], radius=np.full(120, 5.5e-4),
                                            metric=np.ones(120)))
    rc = main(["scan-synth", str(tmp_path / "pat.csv"), "--preset", "easy", "--out",
               str(tmp_path / "scan.npz"), "--truth", str(tmp_path / "truth.csv"), "--half", "left",
               "--arc-length", "0.006", "--u-start", "0.002", "0.003"])
    assert rc == 0
    scan = load_scan(tmp_path / "scan.npz")
    assert scan.shape == (573, 3200) and np.allclose(scan.pitch, (2 * np.pi * 0.05 / 30000, 5e-6))
    assert scan.body_radius == 0.05 and scan.axial_offset == -0.0005
    truth = load_clamps(tmp_path / "truth.csv")
    assert len(truth) > 20 and truth.v.min() >= 0 and truth.v.max() <= 0.0155  # body frame
    capsys.readouterr()
    rc = main(["detect", str(tmp_path / "scan.npz"), "--filament-diameter", "0.0011", "--out",
               str(tmp_path / "det.csv"), "--truth", str(tmp_path / "truth.csv"), "--partial",
               "--debug-png", str(tmp_path / "ov.png")])
    out = capsys.readouterr().out
    assert rc == 0 and "P " in out and "R " in out and (tmp_path / "ov.png").stat().st_size > 1000
    det = load_clamps(tmp_path / "det.csv")
    assert abs(len(det) - len(truth)) <= 0.2 * len(truth)
    assert (tmp_path / "det.csv").read_text().startswith("u_m,v_m,radius_m,metric\n")
    assert c > det.u.max()


def test_detect_bad_input_exits_2_with_a_message(tmp_path, capsys):
    np.savez(tmp_path / "nan.npz", height=np.full((50, 60), np.nan, np.float32), pitch=[1e-5, 5e-6])
    rc = main(["detect", str(tmp_path / "nan.npz"), "--filament-diameter", "0.0011", "--out",
               str(tmp_path / "x.csv")])
    err = capsys.readouterr().err
    assert rc == 2 and "all NaN" in err
    np.savez(tmp_path / "nopitch.npz", height=np.zeros((50, 60), np.float32))
    assert main(["detect", str(tmp_path / "nopitch.npz"), "--out", str(tmp_path / "x.csv")]) == 2
    assert "pitch" in capsys.readouterr().err
    assert main(["scan-synth", str(tmp_path / "absent.csv"), "--out", str(tmp_path / "s.npz")]) == 2


def test_detect_refuses_bad_diameters_before_loading_and_names_non_npz_files(tmp_path, capsys):
    missing = str(tmp_path / "never_read.npz")  # an option error must come before any file is read
    for bad in ("0", "-0.0011", "1.1"):
        assert main(["detect", missing, "--filament-diameter", bad, "--out", str(tmp_path / "x.csv")]) == 2
        err = capsys.readouterr().err
        assert "filament diameter" in err and "never_read" not in err, err
    (tmp_path / "notes.npz").write_text("u_m,v_m\n0.1,0.2\n")
    assert main(["detect", str(tmp_path / "notes.npz"), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "not a zip archive" in err and "pickle" not in err


def test_detect_says_when_it_creates_output_folders(tmp_path, capsys):
    from brush_sim.vision.synth import render_scans
    from brush_sim.vision.synth_presets import ScanGeometry, get_preset
    from brush_sim.vision.io import save_scan

    geom = ScanGeometry(width=0.006, line_length=0.006, left_offset=0.0, arc_length=0.004)
    pat = random_pattern(count=12, circumference=0.008, width=0.006, min_distance=1.1e-3, seed=2,
                         margin=0.6e-3)
    scans, _ = render_scans(pat, get_preset("easy"), geom, halves=("left",), seed=2)
    save_scan(tmp_path / "s.npz", scans[0])
    out = tmp_path / "new" / "deeper" / "det.csv"
    q = tmp_path / "q" / "quality.json"
    assert main(["detect", str(tmp_path / "s.npz"), "--out", str(out), "--partial",
                 "--quality-json", str(q)]) == 0
    text = capsys.readouterr().out
    assert f"created folder {out.parent}" in text and f"created folder {q.parent}" in text
    assert "quality half 0:" in text and out.is_file()
    import json

    rep = json.loads(q.read_text())
    assert rep["halves"][0]["clamps"] == len(load_clamps(out)) and "rejected" in rep["halves"][0]
