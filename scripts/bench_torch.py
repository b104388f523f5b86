#!/usr/bin/env python3
"""The PyTorch side of `m2v learn bench`: the same network, batch and input as m2v-train's
bench (crates/train/src/bench.rs), timed the same way. Prints one JSON object.

  python scripts/bench_torch.py --mode train --backbone small --size 128x96 --batch 128 \
      --head-channels 128 --head-fc 512 --steps 10 --threads 2
"""

import argparse
import json
import pathlib
import sys
import time

import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import m2v_reference as ref  # noqa: E402

MEAN = {"small": [0.485, 0.456, 0.406], "inception-v3": [0.5] * 3}
STD = {"small": [0.229, 0.224, 0.225], "inception-v3": [0.5] * 3}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", choices=["train", "infer"], required=True)
    ap.add_argument("--backbone", default="small")
    ap.add_argument("--size", default="128x96")
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--head-channels", type=int, default=512)
    ap.add_argument("--head-fc", type=int, default=2048)
    ap.add_argument("--small-channels", default="32,64,64,128,128")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--threads", type=int, default=0)
    a = ap.parse_args()
    if a.threads > 0:
        torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    w, h = (int(x) for x in a.size.split("x"))
    net = ref.EmbeddingNet(a.backbone, [int(c) for c in a.small_channels.split(",")],
                           a.head_channels, a.head_fc, 32)
    mean = torch.tensor(MEAN[a.backbone]).view(1, 3, 1, 1)
    std = torch.tensor(STD[a.backbone]).view(1, 3, 1, 1)
    imgs = torch.randint(0, 256, (a.batch, h, w, 3), dtype=torch.uint8)

    def prep(x):
        return (x.permute(0, 3, 1, 2).float() / 255.0 - mean) / std

    if a.mode == "train":
        net.train()
        opt = torch.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-4)
        labels = torch.tensor([i // 16 % 8 for i in range(a.batch)])
        g = torch.Generator().manual_seed(0)
        for s in range(a.warmup + a.steps):
            if s == a.warmup:
                t0 = time.perf_counter()
            emb = net(prep(imgs))
            same = labels[:, None] == labels[None, :]
            eye = torch.eye(a.batch, dtype=torch.bool)
            # a random positive and a random negative per anchor (as the Rust miner)
            pos = torch.multinomial((same & ~eye).float(), 1, generator=g).squeeze(1)
            neg = torch.multinomial((~same).float(), 1, generator=g).squeeze(1)
            loss = ref.triplet_loss(emb, torch.arange(a.batch), pos, neg, 0.2)
            opt.zero_grad()
            loss.backward()
            opt.step()
        dt = time.perf_counter() - t0
        print(json.dumps({"images_per_s": a.steps * a.batch / dt, "threads": torch.get_num_threads()}))
    else:
        net.eval()
        with torch.no_grad():
            net(prep(imgs))
            t0 = time.perf_counter()
            for _ in range(a.steps):
                net(prep(imgs))
            dt = time.perf_counter() - t0
        print(json.dumps({"images_per_s": a.steps * a.batch / dt, "threads": torch.get_num_threads()}))


if __name__ == "__main__":
    main()
