"""PyTorch reference of the Motion2Vec embedding network and losses in crates/model and crates/train.

The same architecture and parameter names as the Rust code (backbone.block{i}.conv.weight,
head.conv1.bn.running_mean, head.spatial_softmax.temperature, ...), so a state dict written
from here (without num_batches_tracked) loads into m2v-model's EmbeddingNet, and the same
formulas for the losses. Used by crates/train/tests/golden/make_fixtures.py (golden tests)
and scripts/bench_torch.py (the training-speed baseline of `m2v learn bench`).
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

SMALL_STRIDES = [2, 2, 1, 2, 1]


class ConvBn(nn.Module):
    """torchvision's BasicConv2d: conv without bias, batch norm (eps 1e-3), ReLU."""

    def __init__(self, c_in, c_out, k, stride, pad):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, k, stride=stride, padding=pad, bias=False)
        self.bn = nn.BatchNorm2d(c_out, eps=0.001)

    def forward(self, x):
        return F.relu(self.bn(self.conv(x)))


class Small(nn.Module):
    def __init__(self, channels):
        super().__init__()
        c_in = 3
        for i, (c, s) in enumerate(zip(channels, SMALL_STRIDES)):
            setattr(self, f"block{i}", ConvBn(c_in, c, 3, s, 1))
            c_in = c
        self.out_channels = channels[-1]

    def forward(self, x):
        for i in range(5):
            x = getattr(self, f"block{i}")(x)
        return x


def spatial_softmax(x, temperature):
    n, c, h, w = x.shape
    p = torch.softmax(x.reshape(n, c, h * w) / temperature, -1)
    pos_x = torch.linspace(-1.0, 1.0, w, dtype=x.dtype).view(1, w).expand(h, w).reshape(-1)
    pos_y = torch.linspace(-1.0, 1.0, h, dtype=x.dtype).view(h, 1).expand(h, w).reshape(-1)
    return torch.cat([(p * pos_x).sum(-1), (p * pos_y).sum(-1)], 1)


class SpatialSoftmax(nn.Module):
    def __init__(self):
        super().__init__()
        self.temperature = nn.Parameter(torch.ones(1))

    def forward(self, x):
        return spatial_softmax(x, self.temperature)


class Head(nn.Module):
    def __init__(self, c_in, channels, fc, dim):
        super().__init__()
        self.conv1 = ConvBn(c_in, channels, 3, 1, 1)
        self.conv2 = ConvBn(channels, channels, 3, 1, 1)
        self.spatial_softmax = SpatialSoftmax()
        self.fc = nn.Linear(2 * channels, fc)
        self.embedding = nn.Linear(fc, dim)

    def forward(self, x):
        f = self.spatial_softmax(self.conv2(self.conv1(x)))
        return F.normalize(self.embedding(F.relu(self.fc(f))), dim=-1, eps=1e-12)


class InceptionTrunk(nn.Module):
    """torchvision's Inception-v3 up to Mixed_5d, with its parameter names."""

    def __init__(self):
        super().__init__()
        import torchvision

        full = torchvision.models.inception_v3(weights=None, aux_logits=True, init_weights=True)
        for name in ["Conv2d_1a_3x3", "Conv2d_2a_3x3", "Conv2d_2b_3x3", "Conv2d_3b_1x1",
                     "Conv2d_4a_3x3", "Mixed_5b", "Mixed_5c", "Mixed_5d"]:
            setattr(self, name, getattr(full, name))
        self.out_channels = 288

    def forward(self, x):
        x = self.Conv2d_2b_3x3(self.Conv2d_2a_3x3(self.Conv2d_1a_3x3(x)))
        x = F.max_pool2d(x, 3, 2)
        x = self.Conv2d_4a_3x3(self.Conv2d_3b_1x1(x))
        x = F.max_pool2d(x, 3, 2)
        return self.Mixed_5d(self.Mixed_5c(self.Mixed_5b(x)))


class EmbeddingNet(nn.Module):
    def __init__(self, backbone="small", small_channels=(32, 64, 64, 128, 128),
                 head_channels=512, head_fc=2048, dim=32):
        super().__init__()
        self.backbone = Small(list(small_channels)) if backbone == "small" else InceptionTrunk()
        self.head = Head(self.backbone.out_channels, head_channels, head_fc, dim)

    def forward(self, x):
        return self.head(self.backbone(x))


def state_dict_for_rust(module):
    """The state dict m2v-model loads: every tensor but num_batches_tracked, float32."""
    return {k: v.detach().float().contiguous() for k, v in module.state_dict().items()
            if not k.endswith("num_batches_tracked")}


def triplet_loss(emb, a, p, n, margin):
    dap = (emb[a] - emb[p]).pow(2).sum(1)
    dan = (emb[a] - emb[n]).pow(2).sum(1)
    return (dap - dan + margin).clamp_min(0).mean()


def npairs_loss(anchors, positives, labels):
    same = (labels[:, None] == labels[None, :]).float()
    target = same / same.sum(1, keepdim=True)
    logp = torch.log_softmax(anchors @ positives.t(), 1)
    return -(target * logp).sum(1).mean()


def _similarity(a, b, temperature):
    d = a.shape[1]
    dist = (a * a).sum(1, keepdim=True) + (b * b).sum(1, keepdim=True).t() - 2 * a @ b.t()
    return -dist / d / temperature


def tcc_cycle_loss(u, v, steps_u, temperature, variance_lambda):
    alpha = torch.softmax(_similarity(u, v, temperature), 1)
    beta = torch.softmax(_similarity(alpha @ v, u, temperature), 1)
    mu = (beta * steps_u[None, :]).sum(1)
    var = ((steps_u[None, :] - mu[:, None]) ** 2 * beta).sum(1)
    log_var = torch.log(var)
    return (torch.exp(-log_var) * (steps_u - mu) ** 2 + variance_lambda * log_var).mean()


def tcc_loss(u, v, steps_u, steps_v, temperature, variance_lambda):
    return 0.5 * (tcc_cycle_loss(u, v, steps_u, temperature, variance_lambda)
                  + tcc_cycle_loss(v, u, steps_v, temperature, variance_lambda))
