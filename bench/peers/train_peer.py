"""PyTorch peer of `d3p bench train`: the same model and losses (tests/train/d3p_torch.py, an
independent re-implementation), AdamW and EMA, on random batches of the preset's shapes.
Prints {"torch": VERSION, "step_s": [seconds per timed step]}.
Run with /usr/bin/python3 (Debian's python3-torch)."""
import argparse
import json
import os
import sys
import time

import torch
import yaml

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "train"))
import d3p_torch  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True, help="config YAML written by d3p (every key)")
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--device", default="cpu")
    a = ap.parse_args()
    with open(a.config) as f:
        c = yaml.safe_load(f)
    for k, v in c.items():  # YAML 1.1 reads '1e-08' (no dot) as a string
        if isinstance(v, str):
            try:
                c[k] = float(v)
            except ValueError:
                pass
    if a.threads > 0:
        torch.set_num_threads(a.threads)
    dev = torch.device(a.device)
    torch.manual_seed(c["seed"])
    dq = da = 8
    model = d3p_torch.Policy(c, dq, da).to(dev)
    ema = d3p_torch.Policy(c, dq, da).to(dev)
    ema.load_state_dict(model.state_dict())
    if c["dko"] and not c["koopman_trainable"]:
        model.K.weight.requires_grad_(False)
        model.V.weight.requires_grad_(False)
    if c["unused_heads"]:
        for p in list(model.regress_header.parameters()) + list(model.action_header.parameters()):
            p.requires_grad_(False)
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=c["lr"], betas=(c["beta1"], c["beta2"]), eps=c["adam_eps"],
                            weight_decay=c["weight_decay"])
    b, v, s, l = c["batch_size"], len(c["cameras"]), c["image_size"], 16
    batch = {
        "images": torch.rand(b, 2, v, 3, s, s, device=dev),
        "aug_images": torch.rand(b, 2, v, 3, s, s, device=dev) if (c["augment"] and c["dko"]) else None,
        "qpos": torch.randn(b, 2, dq, device=dev) * 0.3,
        "action": torch.randn(b, 2, l, da, device=dev) * 0.3,
        "pad": torch.zeros(b, 2, l, device=dev),
    }
    ab = torch.tensor(d3p_torch.alphas_cumprod(c["diffusion_steps"])[0], dtype=torch.float32, device=dev)
    both = c["branches"] == "dual" and c["switch_mode"] == "both"
    n = (4 if both else 2) * b
    times = []
    for i in range(a.warmup + a.steps):
        t0 = time.perf_counter()
        draws = {"k": torch.randint(0, c["diffusion_steps"], (n,)).to(dev),
                 "noise": torch.randn(n, l, da).to(dev),
                 "select": (torch.rand(2 * b) < c["switch_prob"]).float().to(dev)}
        total, _, _ = d3p_torch.losses(model, batch, draws, ab)
        opt.zero_grad(set_to_none=True)
        total.backward()
        opt.step()
        with torch.no_grad():
            step = max(0, i - 1)
            decay = 0.0 if step <= 0 else min(c["ema_max"], 1 - (1 + step) ** -c["ema_power"])
            for pe, pm in zip(ema.parameters(), model.parameters()):
                if pm.requires_grad:
                    pe.mul_(decay).add_(pm, alpha=1 - decay)
                else:
                    pe.copy_(pm)
        if dev.type == "cuda":
            torch.cuda.synchronize()
        else:
            total.item()
        if i >= a.warmup:
            times.append(time.perf_counter() - t0)
    print(json.dumps({"torch": torch.__version__, "step_s": times}))


if __name__ == "__main__":
    main()
