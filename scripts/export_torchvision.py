#!/usr/bin/env python3
"""Write torchvision's Inception-v3 state dict to safetensors, by parameter name.

m2v-model's inception-v3 backbone loads it with `m2v train --backbone inception-v3
--weights FILE` (it reads the tensors up to Mixed_5d and checks every name and shape).

  # ImageNet weights (needs internet once):
  python scripts/export_torchvision.py --weights DEFAULT --out inception_v3_imagenet.safetensors
  # randomly initialised weights (what the golden test uses), seeded:
  python scripts/export_torchvision.py --weights none --seed 0 --out random.safetensors

Needs torch==2.13.0 and torchvision==0.28.0 (e.g. pip install torch==2.13.0 torchvision==0.28.0
safetensors). num_batches_tracked buffers are left out; everything else is float32.
"""

import argparse

import torch
import torchvision
from safetensors.torch import save_file

TRUNK = ("Conv2d_1a_3x3", "Conv2d_2a_3x3", "Conv2d_2b_3x3", "Conv2d_3b_1x1", "Conv2d_4a_3x3",
         "Mixed_5b", "Mixed_5c", "Mixed_5d")


def inception(weights, seed):
    torch.manual_seed(seed)
    if weights.lower() == "none":
        return torchvision.models.inception_v3(weights=None, aux_logits=True, init_weights=True)
    return torchvision.models.inception_v3(weights=weights)


def tensors(model, trunk_only=False, dtype=torch.float32):
    out = {}
    for k, v in model.state_dict().items():
        if k.endswith("num_batches_tracked"):
            continue
        if trunk_only and not k.startswith(TRUNK):
            continue
        out[k] = v.detach().to(dtype).contiguous()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--weights", default="DEFAULT", help="DEFAULT / IMAGENET1K_V1, or none for random init")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random initialisation")
    ap.add_argument("--trunk-only", action="store_true", help="only the tensors up to Mixed_5d")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    model = inception(args.weights, args.seed).eval()
    t = tensors(model, args.trunk_only)
    save_file(t, args.out)
    print(f"wrote {len(t)} tensors ({sum(x.numel() for x in t.values())} values) to {args.out}")


if __name__ == "__main__":
    main()
