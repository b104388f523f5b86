"""What m2v's learning commands write reads back with the field's tools: `m2v embed`'s
.npy files with NumPy, `m2v predict`'s CSVs with the csv module, both from the shipped
model on a small generated set."""
import csv
import json

import numpy as np

from conftest import ROOT


def test_embed_npy_and_predict_csv_read_back(m2v, tmp_path):
    root = tmp_path / "syn"
    m2v("synth", "--out", str(root), "--surgeons", "2", "--trials", "2", "--stitches", "1", "--size", "64x48")
    model = str(ROOT / "models/suturing-quick")
    out = tmp_path / "emb"
    m2v("embed", "--model", model, "--root", str(root), "--trials", "all", "--out", str(out),
        "--cache", str(tmp_path / "cache"))
    index = json.loads((out / "embed.json").read_text())
    assert index["dim"] == 32 and len(index["trials"]) == 4
    for trial, rows in index["trials"].items():
        e = np.load(out / f"{trial}.npy")
        frames = np.load(out / f"{trial}_frames.npy")
        assert e.dtype == np.float32 and e.shape == (rows, 32)
        assert frames.dtype == np.int64 and frames.shape == (rows,)
        assert np.all(np.diff(frames) == 10) and frames[0] == 0
        assert np.allclose(np.linalg.norm(e, axis=1), 1.0, atol=1e-5)
    pred = tmp_path / "pred"
    m2v("predict", "--model", model, "--root", str(root), "--trials", "Suturing_B001", "--out", str(pred),
        "--cache", str(tmp_path / "cache"))
    with open(pred / "Suturing_B001.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    e = np.load(out / "Suturing_B001.npy")
    assert len(rows) == e.shape[0]
    classes = ["IDLE", "G1", "G2", "G3", "G4", "G5", "G6", "G8", "G9", "G10", "G11"]
    for r, v in zip(rows, e):
        p = np.array([float(r[f"p_{c}"]) for c in classes])
        assert abs(p.sum() - 1) < 1e-4 and r["gesture"] == classes[int(p.argmax())]
        assert abs(float(r["confidence"]) - p.max()) < 1e-5
        q = np.array([float(r[f"psm1_{k}"]) for k in ("qx", "qy", "qz", "qw")])
        assert abs(np.linalg.norm(q) - 1) < 1e-4 and q[3] >= 0
        assert np.allclose([float(r[f"e{i}"]) for i in range(32)], v, atol=1e-5)
