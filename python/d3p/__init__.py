"""d3p from Python: datasets, the training loader with T_r, and the policy runtime.

The C++ library bound with pybind11 (d3p._d3p); docs/python.md shows a training loop.

- Dataset(path, split="train"): the windows of a d3p dataset, ds[i] -> dict of numpy arrays;
  a torch.utils.data.Dataset when torch is importable, safe under a DataLoader with workers
  (each process opens its own HDF5 handle, on first use).
- Loader(path, batch_size, ...): the C++ training loader (frame cache, T_r, threads), batches
  as numpy arrays that own the C++ buffers (torch=True: torch tensors on them, no copy).
- Policy(bundle): the runtime of `d3p infer`: reset(), act(images, qpos).
- Errors: d3p.Error (a RuntimeError) for failures, d3p.ConfigError (a d3p.Error and a
  ValueError) for input d3p refuses, IndexError for a bad index; d3p's one-line message.
"""
import json
import os

from ._d3p import ConfigError, Error, Policy, info_json
from . import _d3p

try:  # the torch Dataset base and torch.from_numpy where torch is importable
    import torch as _torch

    _DatasetBase = _torch.utils.data.Dataset
except ImportError:  # numpy only
    _torch = None
    _DatasetBase = object

__all__ = ["Dataset", "Loader", "Policy", "Error", "ConfigError", "info"]


def info(path):
    """The `d3p info --json` document of a dataset, as a dict."""
    return json.loads(info_json(os.fspath(path)))


class Dataset(_DatasetBase):
    """The windows of a d3p dataset (dataset::Reader), map-style.

    ds[i] is a dict: index, episode, t; for frame t: image_t (camera -> [H, W, 3] uint8),
    qpos [Dq], action [l, Da] float32 (raw units), pad_mask [l] bool (rows past the episode
    end), frame, timestamp_ns; the same at t+h with the suffix _th (image_th, qpos_th, ...).
    split: a split name (a file without splits reads whole) or None for every episode.
    """

    def __init__(self, path, split="train", frame_cache_mb=0):
        self.path = os.fspath(path)
        self.split = split
        self.frame_cache_mb = frame_cache_mb
        self._reader = None
        self._pid = None
        self.info = info(self.path)

    def reader(self):
        """This process's d3p._d3p.Reader: opened on first use in each process, so that the
        workers of a DataLoader (forked or spawned) each hold their own HDF5 handle."""
        if self._reader is None or self._pid != os.getpid():
            self._reader = _d3p.Reader(self.path, self.split, self.frame_cache_mb)
            self._pid = os.getpid()
        return self._reader

    def __getstate__(self):  # a spawned worker opens its own
        state = dict(self.__dict__)
        state["_reader"] = state["_pid"] = None
        return state

    def __len__(self):
        return len(self.reader())

    def __getitem__(self, i):
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"{self.path}: window {i} of {n}")
        return self.reader().read(i)

    @property
    def episodes(self):
        """Episode ids of the split."""
        return list(self.reader().episodes)

    @property
    def cameras(self):
        return list(self.reader().cameras)

    def episode(self, e):
        """Episode e of the file: {"start" (global frame), "length", "source", "success"}."""
        return self.reader().episode_table[e]

    @property
    def qpos(self):
        """Every frame's qpos, [N, Dq] float32 (global frame order)."""
        return self.reader().qpos_rows

    def normalizer(self, guard="unit"):
        """Training's per-dimension normaliser (x - center) / range from the p02/p98 stats:
        {"qpos": {"center", "range"}, "action": {...}}."""
        return self.reader().normalizer(guard)

    def image(self, camera, frame):
        """One camera's image of a global frame, [H, W, 3] uint8 (camera: index or name)."""
        if isinstance(camera, str):
            camera = self.cameras.index(camera)
        return self.reader().image(camera, frame)


class Loader:
    """The C++ training loader (train::BatchStream): the batches `d3p train` steps on.

    Yields dicts: images and aug (T_r, with augment) [B, 2, V, 3, S, S] float32 in [0, 1]
    (2: frames t and t+h; V: cameras in `cameras` order), qpos [B, 2, Dq] and action
    [B, 2, l, Da] normalised, pad [B, 2, l], windows [B], step, cursor. Deterministic per seed;
    Loader(..., start=N) yields what a resume at step N would. steps: how many batches
    (None: one epoch). config: more TrainConfig keys (docs/train.md), e.g. image_size=64,
    cameras=["front"], loader_locality=8, prefetch=4; preset: a preset name loaded first.
    torch=True: torch tensors (torch.from_numpy, no copy).
    """

    def __init__(self, path, batch_size=8, split="train", augment=True, seed=42, threads=2,
                 start=0, steps=None, preset=None, torch=False, **config):
        keys = {"data": os.fspath(path), "batch_size": batch_size, "train_split": split,
                "augment": augment, "seed": seed, "workers": threads}
        keys.update(config)
        yaml = f"preset: {preset}\n" if preset else ""
        yaml += "".join(f"{k}: {json.dumps(v)}\n" for k, v in keys.items())
        last = start + steps if steps else 0
        self._stream = _d3p.BatchStream(yaml, start, last)
        if torch and _torch is None:
            raise ConfigError("d3p.Loader(torch=True): torch is not importable")
        self._torch = torch

    def __iter__(self):
        return self

    def __next__(self):
        if self._stream.next_step >= self._stream.last_step:
            raise StopIteration
        batch = self._stream.next()
        if self._torch:
            batch = {k: _torch.from_numpy(v) if hasattr(v, "dtype") else v
                     for k, v in batch.items()}
        return batch

    def __len__(self):
        """Batches left."""
        return self._stream.last_step - self._stream.next_step

    @property
    def step(self):
        """The step the next batch is for (pass it as start= to resume)."""
        return self._stream.next_step

    @property
    def cameras(self):
        return list(self._stream.cameras)

    @property
    def shape(self):
        return dict(self._stream.shape)

    @property
    def num_windows(self):
        return self._stream.num_windows

    @property
    def normalizer(self):
        return self._stream.normalizer

    @property
    def config_yaml(self):
        """The full TrainConfig as YAML (every key)."""
        return self._stream.config_yaml
