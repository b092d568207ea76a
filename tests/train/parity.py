"""Judge of parity_test.cc: rebuilds each dumped model in PyTorch (d3p_torch.py), loads d3p's
weights strictly, runs the same batch and draws, and compares every output to 1e-5."""
import os
import sys

import torch
import yaml

sys.path.insert(0, os.path.dirname(__file__))
import d3p_torch  # noqa: E402

TOL = 1e-5


def check(d):
    with open(os.path.join(d, "config.yaml")) as f:
        c = yaml.safe_load(f)
    torch.manual_seed(0)
    model = d3p_torch.Policy(c, 8, 8)
    model.load_state_dict(d3p_torch.read_tensors(os.path.join(d, "weights.d3pt")), strict=True)
    batch = d3p_torch.read_tensors(os.path.join(d, "batch.d3pt"))
    draws = {"k": batch.pop("k").long(), "noise": batch.pop("noise"), "select": batch.pop("select")}
    ab = torch.tensor(d3p_torch.alphas_cumprod(c["diffusion_steps"])[0], dtype=torch.float32)
    if c.get("student_down_dims"):
        for prm in model.parameters():
            prm.requires_grad_(False)
        for prm in model.student.parameters():
            prm.requires_grad_(True)
        target = d3p_torch.Policy(c, 8, 8)
        target.load_state_dict(d3p_torch.read_tensors(os.path.join(d, "target.d3pt")), strict=True)
        total, terms, extra = d3p_torch.cm_losses(model, target, batch, draws, ab)
    else:
        total, terms, extra = d3p_torch.losses(model, batch, draws, ab)
    total.backward()
    exp = d3p_torch.read_tensors(os.path.join(d, "expected.d3pt"))
    params = dict(model.named_parameters())
    worst, bad = 0.0, []
    for name, want in exp.items():
        if name == "total":
            got = total.reshape(1)
        elif name.startswith("term."):
            got = terms[name[5:]].reshape(1)
        elif name.startswith("grad."):
            got = params[name[5:]].grad
        else:
            got = extra[name]
        err = ((got.detach() - want).abs() / (1 + want.abs())).max().item()
        worst = max(worst, err)
        if err > TOL:
            bad.append(f"{name}: {err:.3g}")
    missing = [t for t in terms if "term." + t not in exp]
    print(f"{os.path.basename(d)}: {len(exp)} tensors, worst rel. error {worst:.3g}, loss {total.item():.6f}")
    if bad or missing:
        print("  MISMATCH:", bad, "missing:", missing)
        return False
    return True


ok = all([check(d) for d in sys.argv[1:]])
sys.exit(0 if ok else 1)
