"""The suite's plots, apart from any subscription: the same functions draw the live
windows of `live.py` (rclpy) and the PNGs of `from_bag.py` (a recorded bag read with
rosbags), and are tested on a recording.

- segment_ribbon: ground truth against the predicted surgemes, frame by frame (Fig. 2);
- embedding_trajectory: the 32-D embeddings projected on their first two principal
  components, coloured by predicted surgeme (Fig. 1 in 2-D);
- tool_tip_paths: the decoded tool-tip paths of both PSMs against the ground truth (Fig. 4).
"""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

CLASSES = ["IDLE", "G1", "G2", "G3", "G4", "G5", "G6", "G8", "G9", "G10", "G11"]


def colour(code):
    cmap = plt.get_cmap("tab20")
    i = CLASSES.index(code) if code in CLASSES else len(CLASSES)
    return cmap(i % 20)


def runs(labels):
    """(start, length, label) of each run of equal labels."""
    out, start = [], 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            out.append((start, i - start, labels[start]))
            start = i
    return out


def segment_ribbon(ax, truth, predicted, fps=3.0):
    """Two ribbons: ground truth (top) and the prediction, time in seconds."""
    ax.clear()
    for row, (name, labels) in enumerate([("truth", truth), ("suite", predicted)]):
        for start, n, code in runs(labels):
            ax.broken_barh([(start / fps, n / fps)], (1 - row + 0.1, 0.8), color=colour(code))
    ax.set_yticks([1.5, 0.5], ["truth", "suite"])
    ax.set_xlabel("time (s)")
    present = sorted({*truth, *predicted}, key=lambda c: CLASSES.index(c) if c in CLASSES else 99)
    ax.legend(handles=[plt.Rectangle((0, 0), 1, 1, color=colour(c)) for c in present],
              labels=present, ncol=min(len(present), 6), fontsize=7, loc="upper center",
              bbox_to_anchor=(0.5, -0.45))
    ax.set_title("surgemes: ground truth against the online suite")


def pca_2d(vectors):
    """The first two principal components of the rows."""
    x = np.asarray(vectors, dtype=np.float64)
    x = x - x.mean(axis=0)
    _, _, vt = np.linalg.svd(x, full_matrices=False)
    return x @ vt[:2].T


def embedding_trajectory(ax, vectors, labels):
    ax.clear()
    if len(vectors) < 2:
        return
    p = pca_2d(vectors)
    ax.plot(p[:, 0], p[:, 1], color="0.8", lw=0.8, zorder=1)
    ax.scatter(p[:, 0], p[:, 1], c=[colour(c) for c in labels], s=12, zorder=2)
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")
    ax.set_title("embedding trajectory (PCA of /motion2vec/embedding)")


def tool_tip_paths(axes, decoded, truth=None):
    """decoded, truth: {arm: (N, 3) positions in m}; one x-y view per arm, in cm."""
    for ax, arm in zip(axes, ("PSM1", "PSM2")):
        ax.clear()
        if truth and arm in truth and len(truth[arm]):
            t = np.asarray(truth[arm]) * 100
            ax.plot(t[:, 0], t[:, 1], color="k", lw=1, label="ground truth")
        if arm in decoded and len(decoded[arm]):
            d = np.asarray(decoded[arm]) * 100
            ax.plot(d[:, 0], d[:, 1], color="tab:red", lw=1, label="decoded (servo_cp)")
        ax.set_title(f"{arm} tool tip in ECM_tip")
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
        ax.axis("equal")
        ax.legend(fontsize=7)


def position_rmse_cm(decoded, truth):
    """RMSE (cm) of decoded against truth positions, per arm, over the common frames."""
    out = {}
    for arm in decoded:
        if arm in truth:
            n = min(len(decoded[arm]), len(truth[arm]))
            if n:
                d = np.asarray(decoded[arm][:n]) - np.asarray(truth[arm][:n])
                out[arm] = float(np.sqrt((d ** 2).sum(axis=1).mean()) * 100)
    return out


def run_summary(predicted, scored_truth, vectors, decoded, truth_paths):
    """What from_bag.py and live.py report of a run: frames, embeddings, frame accuracy over
    the frames that have a ground truth (`scored_truth[i]`, None where there is none), and
    the position RMSE per arm."""
    scored = [(p, t) for p, t in zip(predicted, scored_truth) if t is not None]
    return {
        "frames": len(predicted),
        "embeddings": len(vectors),
        "accuracy": sum(p == t for p, t in scored) / len(scored) if scored else None,
        "position_rmse_cm": position_rmse_cm(decoded, truth_paths),
    }


def save_all(out_dir, truth, predicted, vectors, decoded, truth_paths, fps=3.0):
    """Writes ribbon.png, embedding.png, tool_tips.png into out_dir; returns their paths."""
    from pathlib import Path
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    fig, ax = plt.subplots(figsize=(10, 3.0))
    segment_ribbon(ax, truth, predicted, fps)
    fig.tight_layout()
    paths["ribbon"] = out / "ribbon.png"
    fig.savefig(paths["ribbon"], dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5.5, 5))
    embedding_trajectory(ax, vectors, predicted)
    fig.tight_layout()
    paths["embedding"] = out / "embedding.png"
    fig.savefig(paths["embedding"], dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    tool_tip_paths(axes, decoded, truth_paths)
    fig.tight_layout()
    paths["tool_tips"] = out / "tool_tips.png"
    fig.savefig(paths["tool_tips"], dpi=110)
    plt.close(fig)
    return paths
