"""An independent PyTorch re-implementation of the D3P model and losses (reference §3-4), written
from the reference text for the parity test and the train benchmark's peer. Module and attribute
names follow d3p's so a d3p tensor file loads with load_state_dict(strict=True).
Runs under /usr/bin/python3 with Debian's python3-torch (1.13)."""
import json
import math
import struct

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F


def read_tensors(path):
    """d3p tensor file: b'D3PT', u64 header length, JSON [{name, shape, offset}], float32 data."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:4] == b"D3PT", path
    (n,) = struct.unpack("<Q", data[4:12])
    header = json.loads(data[12:12 + n])
    base = 12 + n
    out = {}
    for e in header:
        count = int(np.prod(e["shape"])) if e["shape"] else 1
        arr = np.frombuffer(data, dtype="<f4", count=count, offset=base + e["offset"])
        out[e["name"]] = torch.from_numpy(arr.copy()).reshape(e["shape"])
    return out


def gn(c, group_channels):
    return nn.GroupNorm(max(1, c // group_channels), c)


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride, gc):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = gn(cout, gc)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = gn(cout, gc)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, 0, bias=False), gn(cout, gc))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class Trunk(nn.Module):
    def __init__(self, w, gc):
        super().__init__()
        self.conv1 = nn.Conv2d(3, w, 7, 2, 3, bias=False)
        self.bn1 = gn(w, gc)
        cin = w
        for i in range(4):
            cout = w << i
            setattr(self, f"layer{i + 1}", nn.Sequential(BasicBlock(cin, cout, 1 if i == 0 else 2, gc),
                                                         BasicBlock(cout, cout, 1, gc)))
            cin = cout
        self.out_channels = cin

    def forward(self, x):
        x = F.max_pool2d(F.relu(self.bn1(self.conv1(x))), 3, 2, 1)
        for i in range(4):
            x = getattr(self, f"layer{i + 1}")(x)
        return x


class SpatialSoftmax(nn.Module):
    def __init__(self, cin, h, w, k):
        super().__init__()
        self.nets = nn.Conv2d(cin, k, 1)
        self.register_buffer("temperature", torch.ones(1))
        px, py = np.meshgrid(np.linspace(-1, 1, w), np.linspace(-1, 1, h))
        self.register_buffer("pos_x", torch.from_numpy(px.reshape(1, h * w)).float())
        self.register_buffer("pos_y", torch.from_numpy(py.reshape(1, h * w)).float())

    def forward(self, x):
        x = self.nets(x)
        n, k = x.shape[:2]
        att = F.softmax(x.reshape(n * k, -1) / self.temperature, dim=1)
        ex = (self.pos_x * att).sum(1, keepdim=True)
        ey = (self.pos_y * att).sum(1, keepdim=True)
        return torch.cat([ex, ey], 1).reshape(n, 2 * k)


class ViewEncoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.backbone = Trunk(c["resnet_width"], c["gn_group_channels"])
        s = c["image_size"] // 32
        self.pool = SpatialSoftmax(self.backbone.out_channels, s, s, c["keypoints"])
        self.proj = nn.Linear(2 * c["keypoints"], c["feature_dim"])
        self.register_buffer("mean", torch.tensor([0.485, 0.456, 0.406]).reshape(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor([0.229, 0.224, 0.225]).reshape(1, 3, 1, 1))

    def forward(self, x):
        return self.proj(self.pool(self.backbone((x - self.mean) / self.std)))


class ResBlock(nn.Module):
    def __init__(self, w):
        super().__init__()
        self.l1 = nn.Linear(w, w)
        self.l2 = nn.Linear(w, w)

    def forward(self, x):
        return x + self.l2(F.relu(self.l1(F.relu(x))))


class ResidualMlp(nn.Module):
    def __init__(self, cin, hidden, blocks, cout):
        super().__init__()
        self.first = nn.Linear(cin, hidden)
        self.n = blocks
        for i in range(blocks):
            setattr(self, f"block{i}", ResBlock(hidden))
        self.last = nn.Linear(hidden, cout)

    def forward(self, x):
        x = self.first(x)
        for i in range(self.n):
            x = getattr(self, f"block{i}")(x)
        return self.last(x)


def mish(x):
    return x * torch.tanh(F.softplus(x))


class CondBlock(nn.Module):
    def __init__(self, cin, cout, cond_dim, k, g):
        super().__init__()
        self.conv0 = nn.Conv1d(cin, cout, k, padding=k // 2)
        self.gn0 = nn.GroupNorm(g, cout)
        self.conv1 = nn.Conv1d(cout, cout, k, padding=k // 2)
        self.gn1 = nn.GroupNorm(g, cout)
        self.film = nn.Linear(cond_dim, 2 * cout)
        self.residual = nn.Conv1d(cin, cout, 1) if cin != cout else None
        self.cout = cout

    def forward(self, x, cond):
        h = mish(self.gn0(self.conv0(x)))
        e = self.film(mish(cond)).reshape(cond.shape[0], 2, self.cout, 1)
        h = e[:, 0] * h + e[:, 1]
        h = mish(self.gn1(self.conv1(h)))
        return h + (x if self.residual is None else self.residual(x))


class Unet1d(nn.Module):
    def __init__(self, input_dim, cond_dim, c):
        super().__init__()
        td = c["time_embed_dim"]
        self.td = td
        self.t1 = nn.Linear(td, 4 * td)
        self.t2 = nn.Linear(4 * td, td)
        cd, k, g = td + cond_dim, c["kernel_size"], c["n_groups"]
        dims = [input_dim] + list(c["down_dims"])
        self.levels = len(c["down_dims"])
        for i in range(self.levels):
            setattr(self, f"down{i}a", CondBlock(dims[i], dims[i + 1], cd, k, g))
            setattr(self, f"down{i}b", CondBlock(dims[i + 1], dims[i + 1], cd, k, g))
            if i + 1 < self.levels:
                setattr(self, f"down{i}s", nn.Conv1d(dims[i + 1], dims[i + 1], 3, 2, 1))
        self.mid0 = CondBlock(dims[-1], dims[-1], cd, k, g)
        self.mid1 = CondBlock(dims[-1], dims[-1], cd, k, g)
        for j, i in enumerate(range(self.levels - 1, 0, -1)):
            cin, cout = dims[i], dims[i + 1]
            setattr(self, f"up{j}a", CondBlock(cout * 2, cin, cd, k, g))
            setattr(self, f"up{j}b", CondBlock(cin, cin, cd, k, g))
            setattr(self, f"up{j}s", nn.ConvTranspose1d(cin, cin, 4, 2, 1))
        s = c["down_dims"][0]
        self.final_conv = nn.Conv1d(s, s, k, padding=k // 2)
        self.final_gn = nn.GroupNorm(g, s)
        self.final_out = nn.Conv1d(s, input_dim, 1)

    def forward(self, x, k, cond):
        half = self.td // 2
        freq = torch.exp(torch.arange(half, dtype=cond.dtype, device=cond.device) * (-math.log(10000.0) / (half - 1)))
        arg = k.to(cond.dtype)[:, None] * freq[None, :]
        temb = self.t2(mish(self.t1(torch.cat([torch.sin(arg), torch.cos(arg)], 1))))
        g = torch.cat([temb, cond], 1)
        x = x.transpose(1, 2)
        skips = []
        for i in range(self.levels):
            x = getattr(self, f"down{i}b")(getattr(self, f"down{i}a")(x, g), g)
            skips.append(x)
            if i + 1 < self.levels:
                x = getattr(self, f"down{i}s")(x)
        x = self.mid1(self.mid0(x, g), g)
        for j in range(self.levels - 1):
            x = torch.cat([x, skips.pop()], 1)
            x = getattr(self, f"up{j}b")(getattr(self, f"up{j}a")(x, g), g)
            x = getattr(self, f"up{j}s")(x)
        x = self.final_out(mish(self.final_gn(self.final_conv(x))))
        return x.transpose(1, 2)


class Decoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.s0 = c["image_size"] // 16
        self.c0 = 4 * c["resnet_width"]
        self.fc = nn.Linear(c["feature_dim"], self.c0 * self.s0 * self.s0)
        cin = self.c0
        for i in range(4):
            cout = 3 if i == 3 else cin // 2
            setattr(self, f"up{i}", nn.ConvTranspose2d(cin, cout, 4, 2, 1))
            if i < 3:
                setattr(self, f"gn{i}", gn(cout, c["gn_group_channels"]))
            cin = cout

    def forward(self, f):
        x = F.relu(self.fc(f)).reshape(f.shape[0], self.c0, self.s0, self.s0)
        for i in range(4):
            x = getattr(self, f"up{i}")(x)
            x = F.relu(getattr(self, f"gn{i}")(x)) if i < 3 else torch.sigmoid(x)
        return x


class Policy(nn.Module):
    def __init__(self, c, dq, da):
        super().__init__()
        self.c = c
        views = len(c["cameras"])
        self.cams = c["cameras"]
        self.z_dim = views * c["feature_dim"]
        for cam in self.cams:
            setattr(self, f"encoder_{cam}", ViewEncoder(c))
        fused = c["branches"] != "visual"
        visual = c["branches"] != "fused"
        need_lp = c["dko"] or (visual and c["visual_condition"] == "latent")
        if fused and c["fused_condition"] == "attention":
            self.fc_act = nn.Linear(dq, c["fused_dim"])
            self.fc_vis = nn.Linear(self.z_dim, c["fused_dim"])
            self.attention_weight = nn.Linear(c["fused_dim"], 1)
        if c["dko"]:
            self.K = nn.Linear(self.z_dim, self.z_dim, bias=False)
            self.V = nn.Linear(c["latent_dim"], self.z_dim, bias=False)
        self.latent_policy = (ResidualMlp(self.z_dim, c["latent_hidden"], c["latent_blocks"], c["latent_dim"])
                              if need_lp else None)
        if c["unused_heads"]:
            self.regress_header = ResidualMlp(self.z_dim, 256, 2, 128)
            self.action_header = ResidualMlp(c["latent_dim"], 256, 2, 128)
        if c["branches"] == "fused":
            cond = self.z_dim + dq if c["fused_condition"] == "concat" else c["fused_dim"]
        else:
            cond = c["latent_dim"] if c["visual_condition"] == "latent" else self.z_dim
        self.unet = Unet1d(da, cond, c)
        self.student = None
        if c.get("student_down_dims"):
            self.student = Unet1d(da, cond, dict(c, down_dims=c["student_down_dims"]))
        self.decoders = []
        if c["recon_weight"] > 0:
            for cam in self.cams:
                setattr(self, f"decoder_{cam}", Decoder(c))
                self.decoders.append(getattr(self, f"decoder_{cam}"))

    def encode(self, images):  # [N, V, 3, S, S]
        return torch.cat([getattr(self, f"encoder_{cam}")(images[:, v]) for v, cam in enumerate(self.cams)], 1)

    def fuse(self, z, q):
        if self.c["fused_condition"] == "concat":
            return torch.cat([z, q], 1)
        f1, f2 = self.fc_act(q), self.fc_vis(z)
        s = F.softmax(torch.cat([self.attention_weight(f1), self.attention_weight(f2)], 1), 1)
        return s[:, 0:1] * f1 + s[:, 1:2] * f2

    def visual_cond(self, z, u):
        return u if self.c["visual_condition"] == "latent" else z


def halves(x):
    return x.transpose(0, 1).reshape((x.shape[0] * 2,) + tuple(x.shape[2:]))


def losses(model, batch, draws, alphas_cumprod):
    """Reference §4: returns (total, {term: value}, extras)."""
    c = model.c
    b = batch["images"].shape[0]
    clean = halves(batch["images"])
    aug = c["dko"] and batch.get("aug_images") is not None
    z_all = model.encode(torch.cat([clean, halves(batch["aug_images"])]) if aug else clean)
    z = z_all[:2 * b]
    q, a, keep = halves(batch["qpos"]), halves(batch["action"]), 1 - halves(batch["pad"])
    u = model.latent_policy(z) if model.latent_policy is not None else None
    target, mask = a, keep
    if c["branches"] == "fused":
        cond = model.fuse(z, q)
    elif c["branches"] == "visual":
        cond = model.visual_cond(z, u)
    elif c["switch_mode"] == "both":
        cond = torch.cat([model.visual_cond(z, u), model.fuse(z, q)])
        target, mask = torch.cat([a, a]), torch.cat([keep, keep])
    else:
        s = draws["select"][:, None]
        cond = s * model.visual_cond(z, u) + (1 - s) * model.fuse(z, q)
    k, eps = draws["k"].long(), draws["noise"]
    ab = alphas_cumprod[k].reshape(-1, 1, 1)
    noisy = ab.sqrt() * target + (1 - ab).sqrt() * eps
    eps_hat = model.unet(noisy, k, cond)
    per = ((eps_hat - eps) ** 2 * mask[:, :, None]).mean((1, 2))
    if per.shape[0] == 4 * b:
        now = 0.5 * (per[:b].mean() + per[2 * b:3 * b].mean())
        ahead = 0.5 * (per[b:2 * b].mean() + per[3 * b:].mean())
    else:
        now, ahead = per[:b].mean(), per[b:].mean()
    total = c["ddpm_weight_now"] * now + c["ddpm_weight_ahead"] * ahead
    terms = {"ddpm_now": now, "ddpm_ahead": ahead, "diffusion": 0.5 * (now + ahead)}
    if c["dko"]:
        z_t, z_h, u_t = z[:b], z[b:], u[:b]
        kvp = F.mse_loss(model.K(z_t.detach() + model.V(u_t)), z_h)
        za_t = z_all[2 * b:3 * b] if aug else z_t
        za_h = z_all[3 * b:] if aug else z_h
        kw, vw = model.K.weight.detach(), model.V.weight.detach()
        fea = F.mse_loss(F.linear(za_t + F.linear(u_t.detach(), vw), kw), za_h)
        reg = (model.K.weight ** 2).sum() + (model.V.weight ** 2).sum()
        total = total + c["dko_weight"] * (c["mu"] * kvp + (1 - c["mu"]) * fea) + c["reg_lambda"] * reg
        terms.update(dko_kvp=kvp, dko_fea=fea, reg=reg)
    if model.decoders:
        f = c["feature_dim"]
        rec = sum(F.mse_loss(d(z[:, v * f:(v + 1) * f]), clean[:, v]) for v, d in enumerate(model.decoders))
        rec = rec / len(model.decoders)
        total = total + c["recon_weight"] * rec
        terms["recon"] = rec
    return total, terms, {"z": z, "cond": cond, "eps_hat": eps_hat}


def cm_losses(model, target, batch, draws, alphas_cumprod):
    """Reference §6.6, the D3P-CM student step: (total, {term: value}, extras). `target` holds
    the EMA student."""
    c = model.c
    b = batch["images"].shape[0]
    K, n_solver = c["diffusion_steps"], c["cm_solver_steps"]
    skip = K // n_solver
    solver = [(i + 1) * skip - 1 for i in range(n_solver)]
    n = draws["k"].long()[:b]
    t = torch.tensor([solver[i] for i in n.tolist()])
    tp = torch.clamp(t - skip, min=0)

    def scalings(tt):
        sc = 10.0 * tt.double()
        return ((0.25 / (sc ** 2 + 0.25)).float().reshape(-1, 1, 1),
                (sc / torch.sqrt(sc ** 2 + 0.25)).float().reshape(-1, 1, 1))

    a = batch["action"][:, 0]
    eps = draws["noise"][:b]
    ab_t = alphas_cumprod[t].reshape(-1, 1, 1)
    ab_p = alphas_cumprod[tp].reshape(-1, 1, 1)
    x_t = ab_t.sqrt() * a + (1 - ab_t).sqrt() * eps
    with torch.no_grad():
        z = model.encode(batch["images"][:, 0])
        q = batch["qpos"][:, 0]
        u = model.latent_policy(z) if model.latent_policy is not None else None
        s = draws["select"][:b][:, None]
        cond = s * model.visual_cond(z, u) + (1 - s) * model.fuse(z, q)
        e = model.unet(x_t, t, cond)
        x0 = (x_t - (1 - ab_t).sqrt() * e) / ab_t.sqrt()
        x_prev = ab_p.sqrt() * x0 + (1 - ab_p).sqrt() * e
        skip_p, out_p = scalings(tp)
        goal = skip_p * x_prev + out_p * target.student(x_prev, tp, cond)
    pred = model.student(x_t, t, cond)
    skip_t, out_t = scalings(t)
    consistency = F.mse_loss(skip_t * x_t + out_t * pred, goal)
    reconstruction = F.mse_loss(pred, a)
    total = c["cm_consistency_weight"] * consistency + c["cm_reconstruction_weight"] * reconstruction
    return total, {"consistency": consistency, "reconstruction": reconstruction}, {"z": z, "eps_hat": pred}


def alphas_cumprod(steps):
    """diffusers squaredcos_cap_v2, in float64."""
    ab = lambda s: math.cos((s + 0.008) / 1.008 * math.pi / 2) ** 2
    betas = [min(1 - ab((i + 1) / steps) / ab(i / steps), 0.999) for i in range(steps)]
    return np.cumprod(1 - np.array(betas)), np.array(betas)
