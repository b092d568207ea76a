"""`import d3p` as a Python user runs it (python/, docs/python.md): windows against h5py, info
as `d3p info --json`, T_r determinism per seed and resume, a DataLoader with 2 workers, a
50-step PyTorch training loop whose loss falls, Policy.act against `d3p infer --json`, and one
clear exception for a bad path or a damaged file.

Environment (tests/python/CMakeLists.txt): D3P (the binary), D3P_TEST_DIR (a work folder),
PYTHONPATH (<build>/python), HDF5_PLUGIN_PATH (d3p's zstd filter plugin, for h5py).
Runs under pytest or unittest with Debian's /usr/bin/python3.
"""
import json
import os
import shutil
import subprocess
import unittest

import h5py
import numpy as np
import torch

import d3p

D3P = os.environ.get("D3P", "d3p")
WORK = os.path.join(os.environ.get("D3P_TEST_DIR", "/tmp/d3p_python_test"), "case")
DATA = os.path.join(WORK, "data.h5")
BUNDLE = os.path.join(WORK, "bundle")


def run(*args):
    return subprocess.run([D3P, *args], check=True, capture_output=True, text=True).stdout


def setUpModule():
    shutil.rmtree(WORK, ignore_errors=True)
    os.makedirs(WORK)
    run("synth", "-o", DATA, "--episodes", "4", "--min-frames", "20", "--max-frames", "24",
        "--image-size", "32")
    run("split", DATA, "--val", "0.25", "--seed", "1")
    run("train", "--preset", "tiny", "--data", DATA, "--out", os.path.join(WORK, "run"),
        "--steps", "2", "--batch-size", "2", "--set", "workers=1", "--set", "warmup_steps=1",
        "--set", "image_size=32")
    run("export", os.path.join(WORK, "run"), "-o", BUNDLE)


class DatasetTest(unittest.TestCase):
    def test_info_is_d3p_info_json(self):
        self.assertEqual(d3p.info(DATA), json.loads(run("info", DATA, "--json")))

    def test_windows_match_h5py(self):
        ds = d3p.Dataset(DATA, split=None)
        info = ds.info
        self.assertEqual(len(ds), info["windows"])
        self.assertEqual(ds.episodes, list(range(info["episodes"])))
        with h5py.File(DATA, "r") as f:
            starts, lengths = f["episodes/start"][:], f["episodes/length"][:]
            h, l = int(f["index"].attrs["h"]), int(f["index"].attrs["l"])
            for i in (0, 7, len(ds) - 1):
                w = ds[i]
                e = int(w["episode"])
                end = starts[e] + lengths[e]
                for suffix, frame in (("", w["frame"]), ("_th", w["frame"] + h)):
                    self.assertEqual(w["frame" + suffix], frame)
                    images = w["image_t" if not suffix else "image_th"]
                    for cam in ds.cameras:
                        np.testing.assert_array_equal(images[cam], f["frames/images/" + cam][frame])
                    np.testing.assert_array_equal(w["qpos" + suffix], f["frames/qpos"][frame])
                    n = min(l, end - frame)
                    np.testing.assert_array_equal(w["pad_mask" + suffix], np.arange(l) >= n)
                    np.testing.assert_array_equal(w["action" + suffix][:n],
                                                  f["frames/action"][frame:frame + n])
                self.assertEqual(w["frame"], starts[e] + w["t"])
        # Zero copy: the arrays live on the C++ buffers.
        self.assertEqual(type(w["qpos"].base).__name__, "PyCapsule")
        self.assertEqual(ds[-1]["index"], len(ds) - 1)
        with self.assertRaises(IndexError):
            ds[len(ds)]

    def test_split_and_normalizer(self):
        info = d3p.info(DATA)
        train = d3p.Dataset(DATA)
        self.assertEqual(train.episodes, info["splits"]["train"])
        self.assertTrue(set(int(train[i]["episode"]) for i in range(len(train)))
                        <= set(info["splits"]["train"]))
        p02 = np.array(info["stats"]["qpos"]["p02"], np.float32)
        p98 = np.array(info["stats"]["qpos"]["p98"], np.float32)
        np.testing.assert_allclose(train.normalizer()["qpos"]["center"], (p02 + p98) / 2,
                                   rtol=1e-6)
        with self.assertRaises(d3p.ConfigError):
            d3p.Dataset(DATA, split="nosuch").episodes

    def test_dataloader_with_two_workers(self):
        ds = d3p.Dataset(DATA)
        want = [ds[i] for i in range(len(ds))]  # the parent's reader is open before the fork
        loader = torch.utils.data.DataLoader(ds, batch_size=5, num_workers=2, shuffle=False)
        seen = 0
        for batch in loader:
            for j, index in enumerate(batch["index"].tolist()):
                w = want[index]
                for cam in ds.cameras:
                    np.testing.assert_array_equal(batch["image_th"][cam][j].numpy(),
                                                  w["image_th"][cam])
                np.testing.assert_array_equal(batch["action"][j].numpy(), w["action"])
                seen += 1
        self.assertEqual(seen, len(ds))
        self.assertEqual(ds._pid, os.getpid())


class LoaderTest(unittest.TestCase):
    def batches(self, **kw):
        args = dict(batch_size=4, seed=3, threads=2, steps=3, image_size=32)
        args.update(kw)
        return list(d3p.Loader(DATA, **args))

    def test_deterministic_per_seed_and_resumable(self):
        a, b = self.batches(), self.batches()
        self.assertEqual(len(a), 3)
        for x, y in zip(a, b):
            for k in ("images", "aug", "qpos", "action", "pad", "windows"):
                np.testing.assert_array_equal(x[k], y[k])
        first = a[0]
        self.assertEqual(first["aug"].shape, (4, 2, 2, 3, 32, 32))
        self.assertEqual(first["action"].shape[:3], (4, 2, 16))
        self.assertEqual(type(first["aug"].base).__name__, "PyCapsule")
        self.assertFalse(np.array_equal(first["aug"], first["images"]))  # T_r ran
        other = self.batches(seed=4)
        self.assertFalse(np.array_equal(other[0]["aug"], first["aug"]))
        resumed = self.batches(start=2, steps=1)
        self.assertEqual(resumed[0]["step"], 2)
        np.testing.assert_array_equal(resumed[0]["aug"], a[2]["aug"])
        np.testing.assert_array_equal(resumed[0]["windows"], a[2]["windows"])
        self.assertNotIn("aug", self.batches(augment=False, steps=1)[0])

    def test_training_loop_loss_falls(self):
        torch.manual_seed(0)
        loader = d3p.Loader(DATA, batch_size=8, seed=0, steps=50, image_size=32, torch=True)
        dq, da = loader.shape["qpos_dim"], loader.shape["action_dim"]
        net = torch.nn.Sequential(torch.nn.Linear(dq + 3, 64), torch.nn.ReLU(),
                                  torch.nn.Linear(64, da))
        opt = torch.optim.Adam(net.parameters(), lr=3e-3)
        losses = []
        for batch in loader:
            x = torch.cat([batch["qpos"][:, 0], batch["aug"][:, 0, 0].mean((2, 3))], 1)
            loss = torch.nn.functional.mse_loss(net(x), batch["action"][:, 0, 0])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
        self.assertEqual(len(losses), 50)
        self.assertLess(np.mean(losses[-5:]), 0.5 * np.mean(losses[:5]), losses)


class PolicyTest(unittest.TestCase):
    def test_act_matches_d3p_infer(self):
        j = json.loads(run("infer", BUNDLE, "--data", DATA, "--episode", "1", "--json",
                           "--seed", "5"))
        ds = d3p.Dataset(DATA, split=None)
        ep = ds.episode(1)
        start, length = ep["start"], ep["length"]
        policy = d3p.Policy(BUNDLE, seed=5)
        self.assertEqual(policy.info["cameras"], ["front", "wrist"])
        qpos = ds.qpos
        h = policy.info["horizon"]
        predicted, losses = np.zeros((length, policy.info["action_dim"]), np.float32), []
        policy.reset()
        for t in range(0, length, h):
            images = {cam: ds.image(cam, start + t) for cam in policy.info["cameras"]}
            r = policy.act(images, qpos[start + t])
            predicted[t:t + h] = r["actions"][:min(h, length - t)]
            losses.append(r["losses"].tolist())
        np.testing.assert_allclose(predicted, np.array(j["predicted"]), atol=1e-5)
        np.testing.assert_allclose(losses, j["test_losses"], rtol=1e-5)
        self.assertGreater(r["timings"]["total_ms"], 0)
        with self.assertRaises(d3p.ConfigError):
            policy.act({"front": images["front"]}, qpos[start])  # wrist missing


class ErrorTest(unittest.TestCase):
    def assertOneLine(self, err, *parts):
        msg = str(err.exception)
        self.assertNotIn("\n", msg)
        for p in parts:
            self.assertIn(p, msg)

    def test_bad_path(self):
        missing = os.path.join(WORK, "missing.h5")
        for make in (lambda: d3p.Dataset(missing), lambda: d3p.Loader(missing),
                     lambda: d3p.Policy(os.path.join(WORK, "nobundle"))):
            with self.assertRaises(d3p.Error) as err:
                make()
            self.assertOneLine(err)

    def test_damaged_files(self):
        bad = os.path.join(WORK, "damaged.h5")
        shutil.copy(DATA, bad)
        os.truncate(bad, os.path.getsize(bad) // 3)
        with self.assertRaises(d3p.Error) as err:
            d3p.Dataset(bad)
        self.assertOneLine(err, bad)
        broken = os.path.join(WORK, "broken")
        shutil.rmtree(broken, ignore_errors=True)
        shutil.copytree(BUNDLE, broken)
        weights = os.path.join(broken, "weights.safetensors")
        os.truncate(weights, os.path.getsize(weights) // 3)
        with self.assertRaises(d3p.Error) as err:
            d3p.Policy(broken)
        self.assertOneLine(err, "weights.safetensors", "truncated")

    def test_bad_config_key(self):
        with self.assertRaises(d3p.ConfigError) as err:
            d3p.Loader(DATA, no_such_key=1)
        self.assertOneLine(err, "no_such_key")
        with self.assertRaises(ValueError):
            d3p.Loader(DATA, cameras=["nosuch"])


if __name__ == "__main__":
    unittest.main()
