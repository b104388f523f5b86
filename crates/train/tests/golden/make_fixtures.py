#!/usr/bin/env python3
"""Writes the golden fixtures of crates/train/tests/train/golden.rs with PyTorch.

  ~/.cache/motion2vec/venv-golden/bin/python crates/train/tests/golden/make_fixtures.py

Needs torch==2.13.0 (the libtorch tch links), torchvision==0.28.0 and safetensors
(`python3 -m venv ~/.cache/motion2vec/venv-golden && ~/.cache/motion2vec/venv-golden/bin/pip
install torch==2.13.0 torchvision==0.28.0 safetensors numpy`). The test suite only reads
the fixtures. Writes:
- losses.safetensors: spatial softmax, triplet, N-pairs and TCC on fixed inputs, with
  their gradients;
- small_net.safetensors: a small-backbone EmbeddingNet's weights (our names), an input
  batch and its embeddings in evaluation mode;
- sequence_pose.safetensors: a biLSTM segmenter (torch.nn.LSTM(bidirectional=True) +
  Linear) with its logits on a fixed input; the pose loss with its gradient; quaternions
  and their sign-canonical form;
- inception.safetensors: torchvision's randomly initialised Inception-v3 up to Mixed_5d
  (scripts/export_torchvision.py; batch-norm affine parameters perturbed so they matter,
  its statistics calibrated on random images so activations keep a trained scale; weights
  rounded to float16 to keep the file small: the expected output is computed from the
  rounded weights), an input and the Mixed_5d output (computed in float64).
"""

import pathlib
import sys

import torch
from safetensors.torch import save_file

here = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(here.parents[3] / "scripts"))
import export_torchvision  # noqa: E402
import m2v_reference as ref  # noqa: E402

torch.manual_seed(0)
torch.set_num_threads(1)


def leaf(*shape):
    return torch.randn(*shape, dtype=torch.float32).requires_grad_(True)


def losses():
    out = {}
    # spatial softmax
    x = leaf(2, 3, 4, 5)
    t = torch.tensor([0.7], requires_grad=True)
    y = ref.spatial_softmax(x, t)
    g = torch.randn_like(y)
    y.backward(g)
    out.update({"ss.x": x, "ss.temperature": t, "ss.upstream": g, "ss.y": y,
                "ss.dx": x.grad, "ss.dtemperature": t.grad})
    # triplet on normalised embeddings
    raw = leaf(10, 8)
    a = torch.tensor([0, 1, 2, 3, 4, 5, 6, 7], dtype=torch.int64)
    p = torch.tensor([1, 0, 3, 2, 5, 4, 7, 6], dtype=torch.int64)
    n = torch.tensor([9, 8, 0, 5, 1, 2, 3, 4], dtype=torch.int64)
    loss = ref.triplet_loss(torch.nn.functional.normalize(raw, dim=-1), a, p, n, 0.2)
    loss.backward()
    out.update({"triplet.raw": raw, "triplet.a": a, "triplet.p": p, "triplet.n": n,
                "triplet.loss": loss.reshape(1), "triplet.draw": raw.grad})
    # n-pairs
    ra, rp = leaf(6, 8), leaf(6, 8)
    labels = torch.tensor([0, 1, 2, 0, 1, 3], dtype=torch.int64)
    nz = torch.nn.functional.normalize
    loss = ref.npairs_loss(nz(ra, dim=-1), nz(rp, dim=-1), labels)
    loss.backward()
    out.update({"npairs.a": ra, "npairs.p": rp, "npairs.labels": labels,
                "npairs.loss": loss.reshape(1), "npairs.da": ra.grad, "npairs.dp": rp.grad})
    # tcc
    ru, rv = leaf(7, 8), leaf(9, 8)
    su = torch.arange(7, dtype=torch.float32) / 7
    sv = torch.arange(9, dtype=torch.float32) / 9
    loss = ref.tcc_loss(nz(ru, dim=-1), nz(rv, dim=-1), su, sv, 0.1, 0.001)
    loss.backward()
    out.update({"tcc.u": ru, "tcc.v": rv, "tcc.su": su, "tcc.sv": sv,
                "tcc.loss": loss.reshape(1), "tcc.du": ru.grad, "tcc.dv": rv.grad})
    return {k: v.detach().contiguous() for k, v in out.items()}


def perturb_batch_norm(model):
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.copy_(0.1 * torch.randn_like(m.running_mean))
                m.running_var.copy_(0.5 + torch.rand_like(m.running_var))
                m.weight.copy_(1 + 0.1 * torch.randn_like(m.weight))
                m.bias.copy_(0.1 * torch.randn_like(m.bias))


def small_net():
    net = ref.EmbeddingNet("small", (4, 6, 6, 8, 8), head_channels=8, head_fc=16, dim=32)
    perturb_batch_norm(net)
    with torch.no_grad():
        net.head.spatial_softmax.temperature.fill_(0.8)
    net.eval()
    x = torch.randn(3, 3, 24, 32)
    with torch.no_grad():
        y = net(x)
    out = {f"net.{k}": v for k, v in ref.state_dict_for_rust(net).items()}
    out.update({"input": x, "output": y})
    return out


def inception():
    model = export_torchvision.inception("none", 0)
    perturb_batch_norm(model)
    trunk = ref.InceptionTrunk()
    trunk.load_state_dict(
        {k: v for k, v in model.state_dict().items() if k.startswith(export_torchvision.TRUNK)})
    # calibrate the batch-norm statistics on random images, as training would, so the
    # activations keep a trained network's scale instead of growing layer by layer
    for m in trunk.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.momentum = None
            m.reset_running_stats()
    trunk.train()
    with torch.no_grad():
        for _ in range(4):
            trunk(torch.randn(4, 3, 96, 128))
        for v in trunk.state_dict().values():
            if v.is_floating_point():
                v.copy_(v.half().float())
    model.load_state_dict(trunk.state_dict(), strict=False)
    trunk.eval()
    x = torch.randn(1, 3, 96, 128)
    with torch.no_grad():
        # the reference in float64, so the tolerance measures tch's float32 error alone
        y = trunk.double()(x.double()).float()
    out = {f"weights.{k}": v for k, v in
           export_torchvision.tensors(model, trunk_only=True, dtype=torch.float16).items()}
    out.update({"input": x, "output": y.contiguous()})
    print(f"inception: Mixed_5d {tuple(y.shape)}, max |y| {y.abs().max():.3f}")
    return out


def sequence_and_pose():
    out = {}
    # the segmenter: nn.LSTM(bidirectional=True) + Linear, our names lstm.* and out.*
    lstm = torch.nn.LSTM(32, 16, num_layers=1, bidirectional=True, batch_first=True)
    lin = torch.nn.Linear(32, 11)
    x = torch.randn(2, 10, 32)
    with torch.no_grad():
        y = lin(lstm(x)[0])
    out.update({f"seg.lstm.{k}": v.detach().contiguous() for k, v in lstm.state_dict().items()})
    out.update({f"seg.out.{k}": v.detach().contiguous() for k, v in lin.state_dict().items()})
    out.update({"seg.input": x, "seg.logits": y})
    # the pose loss: MSE position + (1 - |<q, q'>|) + MSE jaw, mean over the two arms
    pred = leaf(5, 16)
    target = torch.randn(5, 16)
    for a in range(2):
        q = torch.nn.functional.normalize(target[:, 8 * a + 3:8 * a + 7], dim=-1)
        target[:, 8 * a + 3:8 * a + 7] = q
    loss = 0
    for a in range(2):
        o = 8 * a
        pos = torch.nn.functional.mse_loss(pred[:, o:o + 3], target[:, o:o + 3])
        q = torch.nn.functional.normalize(pred[:, o + 3:o + 7], dim=-1)
        rot = (1 - (q * target[:, o + 3:o + 7]).sum(1).abs()).mean()
        jaw = torch.nn.functional.mse_loss(pred[:, o + 7:o + 8], target[:, o + 7:o + 8])
        loss = loss + pos + rot + jaw
    loss = loss / 2
    loss.backward()
    out.update({"pose.pred": pred.detach(), "pose.target": target, "pose.loss": loss.detach().reshape(1),
                "pose.dpred": pred.grad})
    # sign-canonical quaternions: w >= 0
    q = torch.randn(6, 4)
    qn = torch.nn.functional.normalize(q, dim=-1)
    canon = qn * torch.where(qn[:, 3:4] >= 0, 1.0, -1.0)
    out.update({"quat.q": q, "quat.canonical": canon})
    return {k: v.contiguous() for k, v in out.items()}


save_file(losses(), str(here / "losses.safetensors"))
save_file(sequence_and_pose(), str(here / "sequence_pose.safetensors"))
save_file(small_net(), str(here / "small_net.safetensors"))
save_file(inception(), str(here / "inception.safetensors"))
print("wrote", ", ".join(p.name for p in sorted(here.glob("*.safetensors"))))
