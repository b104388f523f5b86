"""viz/: the plots made from a suite recording (read with rosbags) are the ones the live
rclpy script draws; they are written, and their summary agrees with the suite's own."""
import json
import subprocess
import sys

from conftest import ROOT, m2v_bin

sys.path.insert(0, str(ROOT / "viz"))
import from_bag  # noqa: E402
import plots  # noqa: E402


def test_runs_and_pca_helpers():
    assert plots.runs(["a", "a", "b", "a"]) == [(0, 2, "a"), (2, 1, "b"), (3, 1, "a")]
    p = plots.pca_2d([[0, 0, 1], [1, 0, 1], [2, 0, 1]])
    assert p.shape == (3, 2) and abs(abs(p[2, 0] - p[0, 0]) - 2) < 1e-9


def test_plots_from_a_suite_recording(tmp_path):
    rec, js = tmp_path / "suite.mcap", tmp_path / "summary.json"
    subprocess.run([str(m2v_bin()), "suite", str(ROOT / "bags" / "suturing_B001_3fps.mcap"),
                    "--rate", "3", "--no-echo", "--domain-id", "92", "--record", str(rec),
                    "--json", str(js), "--logs", str(tmp_path / "logs")],
                   check=True, capture_output=True, text=True)
    suite = json.loads(js.read_text())
    out = tmp_path / "plots"
    summary = from_bag.main(str(rec), str(out))
    n = suite["embeddings"]
    assert n > 50 and summary["frames"] == suite["segments"] == n
    assert abs(summary["accuracy"] - suite["accuracy"]) < 1e-12
    assert set(summary["position_rmse_cm"]) == {"PSM1", "PSM2"}
    assert all(0 < v < 5 for v in summary["position_rmse_cm"].values())
    for name in ("ribbon.png", "embedding.png", "tool_tips.png"):
        png = (out / name).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000, name
    assert json.loads((out / "summary.json").read_text())["frames"] == n
